import { spawn } from "node:child_process";
import { chromium } from "playwright-core";
const dist = process.argv[2];
import { readFileSync } from "node:fs";
let hash = process.argv[3] ?? "";
if (hash === "three2") {
  const three = readFileSync("../../assets/scenarios/three_state.toml", "utf8").replace('norm = "inf"', 'norm = "2"')
    .replace(/x1 = \[[^\]]*\]\nx2 = \[[^\]]*\]\nx3 = \[[^\]]*\]/, "x1 = [-3.0, 3.0]\nx2 = [-3.0, 3.0]\nx3 = [-3.0, 3.0]");
  hash = "#scenario=" + encodeURIComponent(three);
}
const port = 20000 + Math.floor(Math.random() * 20000);
const server = spawn("python3", ["-m", "http.server", String(port), "--bind", "127.0.0.1", "--directory", dist], { stdio: "ignore" });
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
await sleep(500);
const browser = await chromium.launch({ executablePath: "/usr/bin/chromium", args: [...(process.env.NOGPUFLAG ? [] : ["--disable-gpu"]), "--no-sandbox", ...(process.env.EXTRA ? process.env.EXTRA.split(" ") : [])] });
const [vw, vh] = (process.env.VIEW ?? "1400x860").split("x").map(Number);
const page = await browser.newPage({ viewport: { width: vw, height: vh } });
page.on("worker", (w) => w.on("console", (m) => console.log(`${Math.round(performance.now())} ${m.text()}`)));
page.on("console", (m) => { if (m.text().includes("TIMING")) console.log(`${Math.round(performance.now())} ${m.text()}`); });
await page.addInitScript(() => {
  const t = { gaps: [] }; window.__t = t; let last = null;
  const tick = (now) => { if (last !== null) t.gaps.push([Math.round(last), Math.round(now - last)]); last = now; requestAnimationFrame(tick); };
  requestAnimationFrame(tick);
  const raf = window.requestAnimationFrame.bind(window);
  t.cb = [];
  window.requestAnimationFrame = (f) => raf((ts) => { const a = performance.now(); f(ts); const d = performance.now() - a; if (d > 5) t.cb.push([Math.round(a), Math.round(d)]); });
});
await page.goto(`http://127.0.0.1:${port}/${hash}`);
await page.waitForFunction(() => ["holds", "fails"].includes(document.body.dataset.conditions), null, { timeout: 60000 });
const g = await page.evaluate(() => window.__t.gaps);
console.log("load gaps >40:", JSON.stringify(g.filter(([, d]) => d > 40)));
console.log("load callbacks >5ms:", JSON.stringify(await page.evaluate(() => window.__t.cb)));
await page.evaluate(() => { window.__t.cb = []; });
if (process.env.KEY) { await page.mouse.click(700, 845); await page.keyboard.press(process.env.KEY); await sleep(2000); }
await page.evaluate(() => { window.__t.gaps = []; });
for (let i = 0; i < 30; i++) { await page.mouse.move(600 + i * 5, 400); await sleep(100); }
const g2 = await page.evaluate(() => window.__t.gaps);
const d = g2.map(([, x]) => x);
console.log(`idle+mouse: ${d.length} frames, max ${Math.max(...d)}, median ${d.sort((a, b) => a - b)[d.length >> 1]}`);
console.log("callbacks >5ms:", JSON.stringify(await page.evaluate(() => window.__t.cb.slice(-30))));
await page.screenshot({ path: "/tmp/probe/shot.png" });
console.log("loading:", await page.evaluate(() => document.getElementById("loading")?.innerText));
await browser.close(); server.kill();
