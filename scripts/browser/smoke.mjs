// Browser smoke test: serves dist/ on 127.0.0.1, loads it in headless Chromium, checks that
// the canvas is drawn (pixel statistics), that an interaction changes what is drawn, and that
// a shared link (#scenario=…) opens that scenario instead of the default.
//
// usage: node smoke.mjs DIST_DIR OUT_DIR
// (Playwright gives each launch a fresh temporary profile, so no --user-data-dir is passed.)
import { spawn } from "node:child_process";
import { existsSync, readFileSync, writeFileSync, mkdirSync } from "node:fs";
import { join, resolve } from "node:path";
import { deflateSync } from "node:zlib";
import { chromium } from "playwright-core";

const dist = resolve(process.argv[2] ?? "../../dist");
const out = resolve(process.argv[3] ?? "../../artifacts");
mkdirSync(out, { recursive: true });
const port = 20000 + Math.floor(Math.random() * 20000);
const base = `http://127.0.0.1:${port}/`;

function fail(msg) {
  console.error(`browser smoke test FAILED: ${msg}`);
  process.exitCode = 1;
  throw new Error(msg);
}

const server = spawn("python3", ["-m", "http.server", String(port), "--bind", "127.0.0.1", "--directory", dist], { stdio: "ignore" });
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// Installed in every page: decodes a screenshot (base64 PNG) into its RGBA bytes in the
// page (no extra npm packages), for `stats` and `pixelDiff`.
function pngDecoder() {
  window.__rgba = async (b64) => {
    const img = new Image();
    img.src = "data:image/png;base64," + b64;
    await img.decode();
    const c = document.createElement("canvas");
    c.width = img.width; c.height = img.height;
    const ctx = c.getContext("2d");
    ctx.drawImage(img, 0, 0);
    return ctx.getImageData(0, 0, c.width, c.height).data;
  };
}

async function stats(page, png) {
  // The screenshot's luminance spread, its colours and a sample of its bytes.
  return await page.evaluate(async (b64) => {
    const d = await window.__rgba(b64);
    let sum = 0, sum2 = 0; const colours = new Set();
    for (let i = 0; i < d.length; i += 4) {
      const l = 0.299 * d[i] + 0.587 * d[i + 1] + 0.114 * d[i + 2];
      sum += l; sum2 += l * l;
      if (colours.size < 100000) colours.add((d[i] << 16) | (d[i + 1] << 8) | d[i + 2]);
    }
    const n = d.length / 4, mean = sum / n;
    return { sd: Math.sqrt(Math.max(0, sum2 / n - mean * mean)), colours: colours.size, data: Array.from(d.filter((_, i) => i % 16 === 0)) };
  }, png.toString("base64"));
}

// Installed in every page before its scripts: records, from the fourth frame after the app
// started (the first frames build the font atlas and compile shaders), the longest frame
// of the app — the time its requestAnimationFrame callback (egui's frame: input, layout,
// the background work's share, painting commands) held the page's thread — the longest
// gap between animation frames and the main thread's long tasks (the Long Tasks API: the
// app's frame and the browser's rendering of it, which SwiftShader's raster dominates); and
// every change of a data-* attribute on <body> with its
// time since navigation (performance.now()), so that the test can time "navigation → first
// heatmap" and "edit → updated heatmap" from what the panels publish.
function recorder() {
  const t = { maxGap: 0, maxFrame: 0, frames: 0, log: [], long: [], all: [] };
  window.__perf = t;
  let last = null, afterStart = 0;
  const counting = () => afterStart > 3;
  const tick = (now) => {
    if (!document.getElementById("loading") && document.body) {
      if (afterStart++ === 0) t.firstFrame = now;
    }
    if (counting() && last !== null && now - last > t.maxGap) t.maxGap = now - last;
    if (counting()) t.frames++;
    last = now;
    requestAnimationFrame(tick);
  };
  const raf = window.requestAnimationFrame.bind(window);
  window.requestAnimationFrame = (callback) => raf((now) => {
    const start = performance.now();
    callback(now);
    const took = performance.now() - start;
    if (counting()) t.all.push([start, took]);
    if (counting() && took > 50) t.long.push([Math.round(start), Math.round(took)]);
  });
  requestAnimationFrame(tick);
  t.tasks = [];
  try {
    new PerformanceObserver((list) => {
      for (const e of list.getEntries()) t.tasks.push([e.startTime, e.duration]);
    }).observe({ type: "longtask", buffered: true });
  } catch (_) { /* no Long Tasks API: the frames are still timed */ }
  // When the last key went down (the event's own time, before the page's thread saw it).
  window.addEventListener("keydown", (e) => { t.lastKey = e.timeStamp; }, true);
  t.reset = () => { t.maxGap = 0; t.frames = 0; t.long = []; t.all = []; t.tasks = []; last = null; };
  // One time for all the changes a frame made (they are one batch): the values one publish
  // set together read as simultaneous.
  new MutationObserver((records) => {
    const now = performance.now();
    for (const r of records) {
      if (r.target === document.body && r.attributeName && r.attributeName.startsWith("data-")) {
        t.log.push([now, r.attributeName.slice(5), document.body.getAttribute(r.attributeName)]);
      }
    }
  }).observe(document, { attributes: true, subtree: true });
}

// The app's longest frame (after start-up, see `perf`) may not pass this (ms): the issue's
// limit (its goal is 50 ms). The frame that adopts a 512² map of a 3-state preset took up to
// 107 ms here (124 ms once for 4 states) while the page painted continuously during the
// workers' computing; since it waits for their replies painting only a few frames a second
// (a reply wakes it), the longest frame of a step was 6–44 ms in nine full runs.
const FRAME_LIMIT_MS = 100;
// The editor's typing pause (EDIT_PAUSE_SECS in src/ui/playground.rs).
const EDIT_PAUSE_MS = 350;
const SPEED_VIEWPORT = { width: 700, height: 430 };
const figures = {};
function frameCheck(what, p) {
  figures[`longest frame: ${what} (ms)`] = Math.round(p.maxFrame);
  figures[`longest gap between animation frames: ${what} (ms)`] = Math.round(p.maxGap);
  figures[`longest main-thread task: ${what} (ms)`] = Math.round(p.maxTask);
  console.log(`${what}: longest frame ${p.maxFrame.toFixed(0)} ms over ${p.frames} frames (longest gap between frames ${p.maxGap.toFixed(0)} ms); longest main-thread task ${p.maxTask.toFixed(0)} ms; tasks over 50 ms ${JSON.stringify(p.tasks.slice(0, 12))}`);
  if (p.long.length) console.log(`  frames over 50 ms [start, length]: ${JSON.stringify(p.long.slice(0, 20))}; data-* changes: ${JSON.stringify(p.log.map(([t, k, v]) => [Math.round(t), k, v.slice(0, 30)]).slice(-40))}`);
  if (p.maxFrame > FRAME_LIMIT_MS) fail(`${what}: a frame took ${p.maxFrame.toFixed(0)} ms (limit ${FRAME_LIMIT_MS} ms)`);
}
// The app's longest frame after the page first showed a heatmap: the frames before (the
// wasm module starting, the first egui frames, the first heatmap drawn by code V8 has not
// optimised yet) are the start-up, timed by "navigation → first heatmap" instead.
const perf = (page) => page.evaluate(() => {
  const t = window.__perf;
  const shown = t.log.find(([, k, v]) => k === "analysis" && /^\d+ states/.test(v));
  const after = shown ? shown[0] : Infinity;
  const maxFrame = t.all.filter(([start]) => start > after).reduce((m, [, took]) => Math.max(m, took), 0);
  const tasks = t.tasks.filter(([start]) => start > after);
  const maxTask = tasks.reduce((m, [, took]) => Math.max(m, took), 0);
  return { maxGap: t.maxGap, maxFrame, maxTask, tasks: tasks.map(([s, d]) => [Math.round(s), Math.round(d)]), frames: t.frames, log: t.log, long: t.long };
});
const resetFrames = (page) => page.evaluate(() => window.__perf.reset());
// The first time (ms since navigation) at or after `from` that data-KEY took a value `ok` accepts.
function firstAt(log, key, ok, from = 0) {
  const hit = log.find(([t, k, v]) => t >= from && k === key && ok(v));
  return hit ? hit[0] : null;
}
// Waits until data-KEY has a value `ok` accepts after `from` and returns its time.
async function waitFor(page, key, ok, from, what, timeout = 60000) {
  const started = Date.now();
  while (Date.now() - started < timeout) {
    const t = firstAt((await perf(page)).log, key, ok, from);
    if (t !== null) return t;
    await sleep(50);
  }
  fail(`${what}: data-${key} never settled (${JSON.stringify(await page.evaluate(() => ({ ...document.body.dataset })))})`);
}

// Two screenshots of the same size compared pixel by pixel in the page: the fraction whose
// largest channel difference exceeds 8 levels, and the largest difference.
async function pixelDiff(page, pngA, pngB) {
  return await page.evaluate(async ([a64, b64]) => {
    const [a, b] = [await window.__rgba(a64), await window.__rgba(b64)];
    let differ = 0, largest = 0;
    for (let i = 0; i < a.length; i += 4) {
      const m = Math.max(Math.abs(a[i] - b[i]), Math.abs(a[i + 1] - b[i + 1]), Math.abs(a[i + 2] - b[i + 2]));
      largest = Math.max(largest, m);
      if (m > 8) differ++;
    }
    return { pixels: a.length / 4, fraction: differ / (a.length / 4), largest };
  }, [pngA.toString("base64"), pngB.toString("base64")]);
}

function differingFraction(a, b) {
  let diff = 0;
  for (let i = 0; i + 3 < Math.min(a.length, b.length); i += 4) {
    if (Math.abs(a[i] - b[i]) + Math.abs(a[i + 1] - b[i + 1]) + Math.abs(a[i + 2] - b[i + 2]) > 30) diff++;
  }
  return diff / (a.length / 4);
}

let browser;
try {
  for (let i = 0; i < 50; i++) {
    try { await fetch(base); break; } catch { await sleep(100); }
  }
  browser = await chromium.launch({
    executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
    args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
      "--disable-component-update", "--disable-sync"],
  });
  const newPage = async (viewport = { width: 1400, height: 860 }) => {
    const p = await browser.newPage({ viewport });
    await p.addInitScript(recorder);
    await p.addInitScript(pngDecoder);
    return p;
  };
  // Speed, in a page of 700×430 px, where SwiftShader rasters a frame of the idle app in
  // ~17 ms, so that what is timed is the app (at 1400×860 a frame takes it ~300 ms; see
  // FRAME_LIMIT_MS).
  {
    const page = await newPage(SPEED_VIEWPORT);
    await page.goto(base, { waitUntil: "load" });
    {
      // Speed: navigation → first heatmap and → conditions of Example 1, its frames meanwhile.
      const heatmap = await waitFor(page, "analysis", (v) => v.startsWith("2 states, Example 1"), 0, "Example 1");
      const conditions = await waitFor(page, "conditions", (v) => v === "holds" || v === "fails", 0, "Example 1");
      figures["Example 1: navigation → first heatmap (ms)"] = Math.round(heatmap);
      figures["Example 1: navigation → conditions (ms)"] = Math.round(conditions);
      const load = await page.evaluate(() => ({
        first: window.__perf.firstFrame,
        wasm: performance.getEntriesByType("resource").find((e) => e.name.endsWith(".wasm"))?.responseEnd,
      }));
      // A developer's shortcut: SMOKE_LOG=1 prints every data-* change of the first load.
      if (process.env.SMOKE_LOG) console.log(JSON.stringify((await perf(page)).log.map(([t, k, v]) => [Math.round(t), k, v.slice(0, 60)])));
      figures["Example 1: navigation → the wasm fetched (ms)"] = Math.round(load.wasm);
      figures["Example 1: navigation → first frame (ms)"] = Math.round(load.first);
      console.log(`Example 1: wasm fetched ${load.wasm.toFixed(0)} ms, first frame ${load.first.toFixed(0)} ms, first heatmap ${heatmap.toFixed(0)} ms, conditions ${conditions.toFixed(0)} ms after navigation`);
      frameCheck("Example 1 loading and analysed", await perf(page));
    }
    // An edit of f as a user makes it: the f[x2] field of the editor clicked (the editor
    // scrolled to it), its text selected and typed anew key by key. The edit is adopted after
    // the typing pause (EDIT_PAUSE_SECS); "edit of f → updated heatmap" is that adoption →
    // the heatmap of the adopted system drawn, over three edits, each checked adopted as
    // typed (data-f). Then the same edits through the URL hash, as a link opened in place:
    // adopted at once, without a pause, so its analysis is asked for only then.
    {
      const ex1text = readFileSync(resolve(dist, "../assets/scenarios/example1.toml"), "utf8");
      // Where the time went after an adoption: the analysis' own timing and the app's frames.
      const explain = async (what, adopted, drawn, before) => {
        const log = (await perf(page)).log.slice(before);
        const timing = log.filter(([t, key]) => key === "analysis-timing" && t >= adopted - 1).map(([t, , v]) => `${Math.round(t - adopted)} ms: ${v}`);
        const frames = await page.evaluate(([a, d]) => window.__perf.all.filter(([s]) => s >= a - 100 && s <= d + 20).map(([s, t]) => [Math.round(s - a), Math.round(t)]), [adopted, drawn]);
        console.log(`  ${what}: adopted → drawn ${Math.round(drawn - adopted)} ms (${timing.join("; ")}); app frames [start after adoption, length] ${JSON.stringify(frames)}`);
      };
      // The adoption of `f2` after log entry `before` and the heatmap that followed it.
      const adoption = async (f2, before, what) => {
        const started = Date.now();
        while (Date.now() - started < 30000) {
          const log = (await perf(page)).log.slice(before);
          const adopted = firstAt(log, "f", (v) => v.endsWith("; " + f2));
          const generation = adopted === null ? null : log.find(([t, k]) => t >= adopted && k === "system-generation")?.[2];
          const drawn = generation === undefined || generation === null ? null : firstAt(log, "analysis", (v) => v.startsWith("2 states, Example 1") && v.endsWith(`, generation ${generation}`), adopted);
          if (drawn !== null) return [adopted, drawn];
          await sleep(30);
        }
        fail(`${what}: the edit f2 = ${f2} was not adopted with its heatmap (${JSON.stringify(await page.evaluate(() => ({ ...document.body.dataset })))})`);
      };
      await resetFrames(page);
      await page.mouse.move(150, 200);
      await page.mouse.wheel(0, 120);
      await sleep(600);
      const typed = [], fromKey = [];
      for (const k of [5, 7, 6]) {
        const f2 = `x2^2 - ${k}*x2`;
        const before = (await perf(page)).log.length;
        await page.mouse.click(175, 153);
        await page.keyboard.press("Control+KeyA");
        await page.keyboard.type(f2, { delay: 40 });
        const [adopted, drawn] = await adoption(f2, before, "typed into the editor");
        const lastKey = await page.evaluate(() => window.__perf.lastKey);
        typed.push(drawn - adopted);
        fromKey.push(drawn - lastKey);
        console.log(`  typed f2 = ${f2}: last key → adopted ${Math.round(adopted - lastKey)} ms (the typing pause is ${EDIT_PAUSE_MS} ms) → heatmap ${Math.round(drawn - adopted)} ms`);
        await explain(`typed edit ${k}`, adopted, drawn, before);
        await waitFor(page, "conditions", (v) => v === "holds" || v === "fails", adopted, "the edited Example 1");
      }
      // The analysis asked for during the pause is the one the adoption shows: on this
      // machine it is in long before the pause ends, so the heatmap is drawn in the adopting
      // frame (0 ms), where asking afresh takes ~80–200 ms.
      if (!typed.some((t) => t === 0)) fail(`no typed edit was drawn in the frame that adopted it (${typed.join(", ")} ms): the analysis asked for during the typing pause was not taken over`);
      figures["Example 1: edit of f → updated heatmap (ms, worst of 3)"] = Math.round(Math.max(...typed));
      figures[`Example 1: edit of f, its last key → updated heatmap (ms, worst of 3; the typing pause is ${EDIT_PAUSE_MS} ms)`] = Math.round(Math.max(...fromKey));
      console.log(`edit of f typed → updated heatmap after the adoption: ${typed.map((t) => t.toFixed(0)).join(", ")} ms`);
      frameCheck("three edits of f typed into the editor", await perf(page));
      await resetFrames(page);
      const linked = [];
      for (const k of [4, 8, 5]) {
        const f2 = `x2^2 - ${k}*x2`;
        const before = (await perf(page)).log.length;
        const edited = ex1text.replace('"x2^2 - 6*x2"', `"${f2}"`);
        await page.evaluate((h) => { location.hash = h; }, "#scenario=" + encodeURIComponent(edited));
        const [adopted, drawn] = await adoption(f2, before, "a link opened in place");
        linked.push(drawn - adopted);
        await explain(`link ${k}`, adopted, drawn, before);
        await waitFor(page, "conditions", (v) => v === "holds" || v === "fails", adopted, "the linked Example 1");
      }
      figures["Example 1: an edited link opened in place → its heatmap (ms, worst of 3)"] = Math.round(Math.max(...linked));
      console.log(`an edited link opened in place → its heatmap: ${linked.map((t) => t.toFixed(0)).join(", ")} ms`);
      frameCheck("three edited links opened in place", await perf(page));
      console.log(`workers after the edits: ${await page.evaluate(() => document.body.dataset.workers)}`);
    }
    // The rasterizer's share of a main-thread task: the pointer moved over the heatmap (each
    // move repaints the readout) while nothing is computed. Software WebGL (SwiftShader)
    // makes these tasks long; the app's own frame in them is what FRAME_LIMIT_MS bounds.
    {
      await resetFrames(page);
      for (let i = 0; i < 20; i++) {
        await page.mouse.move(SPEED_VIEWPORT.width / 2 + 3 * i, SPEED_VIEWPORT.height / 2 + (i % 5));
        await sleep(100);
      }
      frameCheck("hovering the heatmap, nothing computed", await perf(page));
    }
    await page.close();
  }
  // A developer's shortcut: SMOKE_SPEED_ONLY=1 stops after the speed figures.
  if (process.env.SMOKE_SPEED_ONLY) {
    console.log(JSON.stringify(figures, null, 1));
    await browser.close();
    process.exit(0);
  }

  const page = await newPage();
  const logs = [];
  page.on("console", (m) => logs.push(`${m.type()}: ${m.text()}`));
  page.on("pageerror", (e) => logs.push(`pageerror: ${e}`));
  await page.goto(base, { waitUntil: "load" });
  await page.waitForFunction(() => document.getElementById("loading") === null, null, { timeout: 90000 })
    .catch(() => fail("the app did not start: " + logs.join("\n")));
  await page.waitForFunction(() => document.title.includes("Example 1"), null, { timeout: 60000 })
    .catch(() => fail(`the default scenario did not show (title: ${logs.join("\n")})`));
  await sleep(3000);
  const shotA = await page.screenshot();
  writeFileSync(join(out, "browser-default.png"), shotA);
  const a = await stats(page, shotA);
  console.log(`default view: luminance sd ${a.sd.toFixed(1)}, ${a.colours} colours`);
  if (a.sd < 10 || a.colours < 50) fail(`the canvas looks blank (sd ${a.sd}, ${a.colours} colours)`);

  // Interaction: focus the canvas and switch to the phase portrait (Alt+2).
  await page.mouse.click(700, 845);
  await page.keyboard.press("Alt+Digit2");
  await sleep(2500);
  const shotB = await page.screenshot();
  writeFileSync(join(out, "browser-phase.png"), shotB);
  const b = await stats(page, shotB);
  const changed = differingFraction(a.data, b.data);
  console.log(`after Alt+2: ${(100 * changed).toFixed(1)}% of sampled pixels changed`);
  if (changed < 0.02) fail("the interaction did not change what is drawn");

  // Export PNG (Ctrl+E) arrives as a download of the current view.
  const download = page.waitForEvent("download", { timeout: 20000 }).catch(() => null);
  await page.keyboard.press("Control+KeyE");
  const dl = await download;
  if (!dl) fail("Ctrl+E did not download a PNG of the view");
  const exported = join(out, "browser-export-" + dl.suggestedFilename());
  await dl.saveAs(exported);
  const png = readFileSync(exported);
  if (png.length < 1000 || png.toString("latin1", 1, 4) !== "PNG") fail("the exported file is not a PNG");
  console.log(`Ctrl+E downloaded ${dl.suggestedFilename()} (${png.readUInt32BE(16)}×${png.readUInt32BE(20)} px)`);
  if (!dl.suggestedFilename().startsWith("example_1_di_bernardo_fiore-")) fail(`the figure is not named after the scenario: ${dl.suggestedFilename()}`);

  // The decay figure as SVG (Alt+3, Ctrl+Shift+E): vector shapes and text, no UI chrome.
  await page.keyboard.press("Alt+Digit3");
  await sleep(1000);
  const svgDownload = page.waitForEvent("download", { timeout: 20000 }).catch(() => null);
  await page.keyboard.press("Control+Shift+KeyE");
  const svgDl = await svgDownload;
  if (!svgDl) fail("Ctrl+Shift+E did not download an SVG of the view");
  const svgPath = join(out, "browser-export-" + svgDl.suggestedFilename());
  await svgDl.saveAs(svgPath);
  const svg = readFileSync(svgPath, "utf8");
  if (!svg.startsWith("<svg") || !svg.includes(">switched control</text>")) fail("the SVG export is not the decay figure");
  if (svg.includes("hide open loop")) fail("the SVG export carries UI chrome");
  console.log(`Ctrl+Shift+E downloaded ${svgDl.suggestedFilename()} (${svg.length} bytes)`);
  const pairs = await page.evaluate(() => document.body.dataset.pairs);
  if (pairs !== "1") fail(`data-pairs should list the scenario's one pair, not ${pairs}`);

  // Switching presets between 2 and 3 states (#preset=STEM in the URL opens a shipped
  // scenario) with the pointer on the heatmap: at every sample, each panel published on
  // <body> is either for the system on screen or says "updating" — never another system —
  // and nothing panics.
  const truth = () => page.evaluate(() => ({ ...document.body.dataset }));
  const presets = [["three_state", 3], ["example1", 2], ["three_state", 3], ["damped_pendulum", 2]];
  await resetFrames(page);
  for (const [stem, n] of presets) {
    await page.evaluate((s) => { location.hash = "#preset=" + s; }, stem);
    const started = Date.now();
    let settled = null;
    while (Date.now() - started < 60000) {
      await page.mouse.move(700 + Math.random() * 40, 420 + Math.random() * 40);
      await sleep(100);
      const t = await truth();
      if (t.panic) fail(`panic after #preset=${stem}: ${t.panic}`);
      for (const key of ["analysis", "conditions", "pair"]) {
        if (t[key] === undefined) fail(`data-${key} is not published`);
      }
      if (!["updating", "none"].includes(t.analysis)) {
        if (!t.analysis.startsWith(`${t.states} states, ${t.scenario}`)) {
          fail(`#preset=${stem}: the heatmap shows "${t.analysis}" beside the system "${t.scenario}" (${t.states} states)`);
        }
      }
      if (Number(t.states) === n && t.analysis.startsWith(`${n} states`) && t.pair !== "updating") {
        settled = t;
        break;
      }
    }
    if (!settled) fail(`#preset=${stem}: the panels never showed the ${n}-state system (${JSON.stringify(await truth())})`);
    console.log(`#preset=${stem}: ${settled.analysis}; conditions ${settled.conditions}; pair ${settled.pair} (${Date.now() - started} ms)`);
  }
  await page.waitForFunction(() => ["holds", "fails"].includes(document.body.dataset.conditions), null, { timeout: 60000 })
    .catch(() => fail("the last preset's conditions were never checked"));
  frameCheck("switching presets 3→2→3→2 states", await perf(page));
  console.log(`workers after the presets: ${await page.evaluate(() => document.body.dataset.workers)}`);
  writeFileSync(join(out, "browser-presets.png"), await page.screenshot());

  // The design report (written by `contraction-lab report` before this test) opens from
  // the file system with no network, and every figure in it is drawn.
  const reportPath = resolve(out, "report", "report.html");
  if (!existsSync(reportPath)) fail(`no design report at ${reportPath}`);
  const rp = await browser.newPage({ viewport: { width: 1000, height: 900 } });
  const requests = [];
  rp.on("request", (r) => { if (!r.url().startsWith("file:") && !r.url().startsWith("data:")) requests.push(r.url()); });
  await rp.goto("file://" + reportPath, { waitUntil: "load" });
  const imgs = await rp.evaluate(() => [...document.images].map((i) => ({ ok: i.complete && i.naturalWidth > 0, w: i.naturalWidth, alt: i.alt })));
  if (imgs.length !== 5) fail(`the report should have 5 figures, not ${imgs.length}`);
  for (const i of imgs) if (!i.ok) fail(`a report figure is not drawn: ${i.alt}`);
  if (requests.length) fail(`the report reached for the network: ${requests.join(", ")}`);
  writeFileSync(join(out, "browser-report.png"), await rp.screenshot({ fullPage: true }));
  console.log(`design report: ${imgs.length} figures drawn offline (${imgs.map((i) => i.w).join(", ")} px wide)`);
  await rp.close();

  // A 3-state, 2-norm system with the automatic H on C_d = [-3, 3]³ through a shared link:
  // navigation → first heatmap and → conditions, and its frames meanwhile.
  {
    const three = readFileSync(resolve(dist, "../assets/scenarios/three_state.toml"), "utf8")
      .replace('norm = "inf"', 'norm = "2"')
      .replace(/x1 = \[[^\]]*\]\nx2 = \[[^\]]*\]\nx3 = \[[^\]]*\]/, "x1 = [-3.0, 3.0]\nx2 = [-3.0, 3.0]\nx3 = [-3.0, 3.0]");
    if (!three.includes('norm = "2"') || !three.includes("x3 = [-3.0, 3.0]")) fail("could not make the 3-state 2-norm link");
    const p3 = await newPage(SPEED_VIEWPORT);
    await p3.goto(base + "#scenario=" + encodeURIComponent(three), { waitUntil: "load" });
    const heatmap = await waitFor(p3, "analysis", (v) => v.startsWith("3 states"), 0, "the 3-state link");
    const conditions = await waitFor(p3, "conditions", (v) => v === "holds" || v === "fails", 0, "the 3-state link");
    figures["3-state 2-norm link: navigation → first heatmap (ms)"] = Math.round(heatmap);
    figures["3-state 2-norm link: navigation → conditions (ms)"] = Math.round(conditions);
    console.log(`3-state 2-norm link: first heatmap ${heatmap.toFixed(0)} ms, conditions ${conditions.toFixed(0)} ms after navigation`);
    frameCheck("the 3-state link loading and analysed", await perf(p3));
    writeFileSync(join(out, "browser-three-state-2norm.png"), await p3.screenshot());
    await p3.close();
  }

  // A scenario with uncertain parameters through a shared link: the Parameters view's plane
  // (decided on the workers as soon as the heatmap is in) finishes with the CLI's counts
  // (`sweep --x a --y b --cells 16`, the view's default), and no frame is slow meanwhile.
  {
    const ranged = [
      'name = "Ranged linear"', 'states = ["x1", "x2"]', 'f = ["-a*x1 + b*x2", "-2*x2"]', 'g = [["0"], ["1"]]',
      "[params]", "a = { value = 3.0, range = [0.5, 4.0] }", "b = { value = 0.0, range = [-2.0, 2.0] }",
      "[measure]", 'norm = "inf"', "c_bar = 1.0", "[region]", "x1 = [-1.0, 1.0]", "x2 = [-1.0, 1.0]",
      "[[pairs]]", "x0 = [0.5, 0.5]", "y0 = [-0.5, 0.2]", "t_end = 3.0", "",
    ].join("\n");
    const file = join(out, "ranged.toml");
    writeFileSync(file, ranged);
    const cli = resolve(dist, "../target/debug/contraction-lab");
    if (!existsSync(cli)) fail(`the parameter plane's counts need the CLI at ${cli} (cargo build --bin contraction-lab)`);
    const { execFileSync } = await import("node:child_process");
    const plane = JSON.parse(execFileSync(cli, ["sweep", file, "--x", "a", "--y", "b", "--cells", "16", "--format", "json"], { encoding: "utf8" }));
    const flat = plane.verdict.flat();
    const want = { certified: flat.filter((v) => v === "certified").length, refuted: flat.filter((v) => v === "counterexample").length, undecided: flat.filter((v) => v === "undecided").length };
    const pp = await newPage(SPEED_VIEWPORT);
    await pp.goto(base + "#scenario=" + encodeURIComponent(ranged), { waitUntil: "load" });
    const done = await waitFor(pp, "params-done", (v) => v === "true", 0, "the ranged link's parameter plane", 120000);
    const d = await pp.evaluate(() => ({ ...document.body.dataset }));
    const got = { certified: Number(d.paramsCertified), refuted: Number(d.paramsRefuted), undecided: Number(d.paramsUndecided) };
    if (d.paramsAxes !== "a × b" || d.paramsCells !== "16" || d.paramsDecided !== "256" || JSON.stringify(got) !== JSON.stringify(want))
      fail(`the parameter plane in the page (${JSON.stringify(d)}) is not the CLI's ${JSON.stringify(want)} over 16 × 16 cells`);
    figures["ranged link: navigation → parameter plane decided (ms)"] = Math.round(done);
    console.log(`ranged link: the 16 × 16 parameter plane decided ${done.toFixed(0)} ms after navigation, ${JSON.stringify(got)} as the CLI's sweep`);
    frameCheck("the parameter plane decided on the workers", await perf(pp));
    await pp.close();
  }

  // A shared link opens its scenario.
  const toml = readFileSync(resolve(dist, "../assets/scenarios/van_der_pol.toml"), "utf8");
  const page2 = await newPage();
  await page2.goto(base + "#scenario=" + encodeURIComponent(toml), { waitUntil: "load" });
  await page2.waitForFunction(() => document.title.includes("Van der Pol"), null, { timeout: 90000 })
    .catch(() => fail("the shared link did not open its scenario"));
  await sleep(3000);
  const shotC = await page2.screenshot();
  writeFileSync(join(out, "browser-shared-link.png"), shotC);
  const c = await stats(page2, shotC);
  if (c.sd < 10) fail("the shared-link view looks blank");
  console.log(`shared link: title "${await page2.title()}", luminance sd ${c.sd.toFixed(1)}`);

  // A broken shared link (#28): its f does not compile. The page opens usable, with
  // Example 1's heatmap on screen (no "computing the first map…" for a system that never
  // comes) and the link's error on the status line.
  {
    const p = await newPage(SPEED_VIEWPORT);
    await p.goto(base + "#scenario=" + encodeURIComponent("states = [\"x1\"]\nf = [\"1/\"]"), { waitUntil: "load" });
    await waitFor(p, "analysis", (v) => v !== "none" && /^\d+ states/.test(v), 0, "a broken shared link", 90000);
    const d = await p.evaluate(() => ({ ...document.body.dataset }));
    writeFileSync(join(out, "browser-broken-link.png"), await p.screenshot());
    await p.close();
    console.log(`broken shared link: heatmap ${d.analysis}; status "${d.status}"`);
    if (!d.analysis.startsWith("2 states, Example 1")) fail(`a broken link should show Example 1, got ${d.analysis}`);
    if (!/shared link.*error/.test(d.status ?? "")) fail(`a broken link should say its error, the status is "${d.status}"`);
  }

  // A compressed link (z1: and the TOML deflated, base64url, as the app's Share link writes
  // it) opens its scenario; one with a character changed opens Example 1 with the
  // broken-link error.
  {
    const link = "z1:" + deflateSync(Buffer.from(toml, "utf8"), { level: 9 }).toString("base64url");
    const p = await newPage(SPEED_VIEWPORT);
    await p.goto(base + "#scenario=" + link, { waitUntil: "load" });
    await waitFor(p, "analysis", (v) => /^\d+ states, Van der Pol/.test(v), 0, "a compressed shared link", 90000);
    console.log(`compressed shared link: ${link.length} characters (percent-encoded: ${encodeURIComponent(toml).length})`);
    await p.close();
    const k = Math.floor(link.length / 2);
    const damaged = link.slice(0, k) + (link[k] === "A" ? "B" : "A") + link.slice(k + 1);
    const q = await newPage(SPEED_VIEWPORT);
    await q.goto(base + "#scenario=" + damaged, { waitUntil: "load" });
    await waitFor(q, "analysis", (v) => v !== "none" && /^\d+ states/.test(v), 0, "a damaged compressed link", 90000);
    const d = await q.evaluate(() => ({ ...document.body.dataset }));
    await q.close();
    console.log(`damaged compressed link: heatmap ${d.analysis}; status "${d.status}"`);
    if (!d.analysis.startsWith("2 states, Example 1")) fail(`a damaged link should show Example 1, got ${d.analysis}`);
    if (!/shared link.*error.*damaged/.test(d.status ?? "")) fail(`a damaged link should say so, the status is "${d.status}"`);
  }

  // The last session comes back (#28): an edit of f, then a reload of the page (the same
  // browser context, so localStorage is kept) shows the edited system, not Example 1.
  {
    const p = await newPage(SPEED_VIEWPORT);
    await p.goto(base, { waitUntil: "load" });
    await waitFor(p, "analysis", (v) => v.startsWith("2 states, Example 1"), 0, "Example 1 before the session", 90000);
    const f2 = "x2^2 - 4*x2";
    // The editor scrolled as in the speed test above, which puts f[x2] under (175, 153).
    await p.mouse.move(150, 200);
    await p.mouse.wheel(0, 120);
    await sleep(600);
    await p.mouse.click(175, 153);
    await p.keyboard.press("Control+KeyA");
    await p.keyboard.type(f2, { delay: 40 });
    await waitFor(p, "f", (v) => v.endsWith(f2), 0, "the edit before the reload", 30000);
    // The session is saved a second after the edit (src/ui/app.rs, AUTO_SAVE).
    const started = Date.now();
    while (Date.now() - started < 10000 && !(await p.evaluate((f) => (localStorage.getItem("contraction-lab") ?? "").includes(f), f2))) await sleep(200);
    await p.reload({ waitUntil: "load" });
    await waitFor(p, "analysis", (v) => /^2 states/.test(v), 0, "the page after the reload", 90000);
    const d = await p.evaluate(() => ({ ...document.body.dataset }));
    await p.close();
    console.log(`after a reload: f = ${d.f}; heatmap ${d.analysis}`);
    if (!(d.f ?? "").endsWith(f2)) fail(`the reloaded page lost the edited f (${f2}): data-f is "${d.f}"`);
  }

  // The μ map on the page's GPU (WebGL2 here: SwiftShader): the mu slider held by the
  // pointer is previewed by the generated shader and adopted on release. The preview and
  // the CPU map that follows (the same mu and colour scale, Σ and C_d hidden) must be the
  // same picture, and
  // no frame of the drag may stall.
  {
    const truth2 = () => page2.evaluate(() => ({ ...document.body.dataset }));
    await page2.waitForFunction(() => (document.body.dataset.analysis ?? "").startsWith("2 states, Van der Pol"), null, { timeout: 60000 });
    // Σ and C_d off, the colour scale locked (a new μ range would rescale the CPU map).
    for (const [x, y] of [[447, 93], [481, 93], [622, 93]]) await page2.mouse.click(x, y);
    await sleep(1500);
    const before = await truth2();
    // The mu slider's handle in the left panel at 1400×860 (browser-shared-link.png).
    const [hx, hy] = [85, 478];
    await resetFrames(page2);
    await page2.mouse.move(hx, hy);
    await page2.mouse.down();
    for (let i = 1; i <= 5; i++) { await page2.mouse.move(hx + 4 * i, hy); await sleep(60); }
    const previewed = await waitFor(page2, "heatmap-preview", (v) => v.startsWith("2 states, Van der Pol oscillator, on "), 0, "the GPU preview of the held slider", 20000);
    await sleep(1000); // past the typing pause: held, so not adopted
    const held = await truth2();
    if (held.systemGeneration !== before.systemGeneration) fail(`the held slider's edit was adopted (generation ${before.systemGeneration} → ${held.systemGeneration})`);
    const clip = { x: 560, y: 150, width: 300, height: 440 };
    const shotP = await page2.screenshot({ clip });
    const still = await truth2();
    if (still.heatmapPreview !== held.heatmapPreview || still.systemGeneration !== held.systemGeneration) fail("the preview went away during its screenshot");
    await page2.mouse.up();
    await waitFor(page2, "analysis", (v) => v.startsWith("2 states, Van der Pol"), previewed, "the released slider's analysis");
    await page2.waitForFunction((g) => document.body.dataset.systemGeneration !== g && document.body.dataset.heatmapPreview === "none", held.systemGeneration, { timeout: 30000 })
      .catch(() => fail("the released slider's edit was not adopted"));
    await sleep(1500);
    const shotM = await page2.screenshot({ clip });
    writeFileSync(join(out, "browser-gpu-preview.png"), shotP);
    writeFileSync(join(out, "browser-gpu-preview-cpu-map.png"), shotM);
    const d = await pixelDiff(page2, shotP, shotM);
    const { sd } = await stats(page2, shotP);
    figures["GPU preview against the CPU map: pixels differing by > 8 levels (%)"] = Number((100 * d.fraction).toFixed(2));
    console.log(`GPU preview (${held.heatmapPreview}): ${(100 * d.fraction).toFixed(2)}% of ${d.pixels} pixels differ from the CPU map by more than 8 levels (largest difference ${d.largest}); luminance sd ${sd.toFixed(1)}`);
    if (sd < 10) fail("the GPU preview looks blank");
    if (d.fraction > 0.02) fail(`the GPU preview is not the CPU map: ${(100 * d.fraction).toFixed(1)}% of its pixels differ`);
    frameCheck("dragging the mu slider, previewed on the GPU", await perf(page2));
  }

  // The design assistant runs in wasm: synthesize u+ for Example 1 from u+ = 0 (Alt+S),
  // which certifies the result; then certify the weak gain u+ = -5*x2 (Alt+C), which has
  // a counterexample. Outcomes are published as data-* attributes on <body>.
  const ex1 = readFileSync(resolve(dist, "../assets/scenarios/example1.toml"), "utf8");
  const design = async (uPlus, key, name, source = ex1, title = "Example 1", viewport = undefined, after = null) => {
    const p = await newPage(viewport);
    const size = p.viewportSize();
    const plogs = [];
    p.on("pageerror", (e) => plogs.push(`pageerror: ${e}`));
    const text = source.replace(/^u_plus = \[.*\]$/m, `u_plus = ["${uPlus}"]`);
    if (!text.includes(`u_plus = ["${uPlus}"]`)) fail(`${name}: could not set u_plus`);
    await p.goto(base + "#scenario=" + encodeURIComponent(text), { waitUntil: "load" });
    await p.waitForFunction((t) => document.title.includes(t), title, { timeout: 90000 })
      .catch(() => fail(`${name}: the scenario did not open`));
    await sleep(2000);
    await p.mouse.click(size.width / 2, size.height - 15);
    await resetFrames(p);
    const pressed = await p.evaluate(() => performance.now());
    await p.keyboard.press(key);
    await p.waitForFunction(() => ["certified", "counterexample", "undecided"].includes(document.body.dataset.certificate),
      null, { timeout: 240000 })
      .catch(async () => fail(`${name}: no certificate (synthesis: ${await p.evaluate(() => document.body.dataset.synthesis)}) ${plogs.join("\n")}`));
    const timing = await perf(p);
    frameCheck(name, timing);
    // Seconds from the key to the law on screen and to the certificate's verdict.
    const since = (t) => (t === null ? null : Math.round(t - pressed) / 1000);
    const law = since(firstAt(timing.log, "synthesis", () => true, pressed));
    const verdict = since(firstAt(timing.log, "certificate", (v) => v !== "running" && v !== "none", pressed));
    await sleep(1500);
    const shot = await p.screenshot();
    writeFileSync(join(out, `browser-${name}.png`), shot);
    const extra = after ? await after(p) : {};
    const r = await p.evaluate(() => ({ ...document.body.dataset }));
    await p.close();
    return { ...r, ...extra, law_s: law, verdict_s: verdict };
  };
  const synth = await design("0", "Alt+KeyS", "synthesize");
  console.log(`Alt+S: u+ = ${synth.synthesis}, certificate ${synth.certificate}`);
  if (!synth.synthesis || synth.synthesis.startsWith("error")) fail(`synthesis failed in the browser: ${synth.synthesis}`);
  if (synth.certificate !== "certified") fail(`the synthesized law was not certified in the browser: ${synth.certificate}`);
  const weak = await design("-5*x2", "Alt+KeyC", "certify-weak-gain");
  console.log(`Alt+C on u+ = -5*x2: ${weak.certificate}`);
  if (weak.certificate !== "counterexample") fail(`u+ = -5*x2 should have a counterexample, got ${weak.certificate}`);
  // n = 3 and 4 in the browser: the reactors from u+ = 0; Alt+S designs a 2-norm law on a
  // worker (LMIs by cutting planes, refined on the certificate: the CLI's law), and the
  // certificate (on a worker too) proves it.
  for (const [stem, n, title] of [["cstr_consecutive", 3, "consecutive reactions"], ["cstr_jacketed", 4, "Jacketed CSTR"]]) {
    const source = readFileSync(resolve(dist, `../assets/scenarios/${stem}.toml`), "utf8");
    // On the 3-state page, Alt+W then shows the worst over the hidden state (on a worker).
    const worst = async (p) => {
      await resetFrames(p);
      const from = await p.evaluate(() => performance.now());
      await p.keyboard.press("Alt+KeyW");
      const t = await waitFor(p, "projection", (v) => v.includes("cells proved"), from, "the worst over the hidden states", 120000);
      frameCheck(`worst over the hidden states (n = ${n})`, await perf(p));
      await sleep(1000);
      writeFileSync(join(out, `browser-worst-n${n}.png`), await p.screenshot());
      return { worst_s: Math.round(t - from) / 1000 };
    };
    const r = await design("0", "Alt+KeyS", `synthesize-n${n}`, source, title, undefined, n === 3 ? worst : null);
    if (n === 3) {
      figures["n = 3 reactor: Alt+W → worst over the hidden state drawn (s)"] = r.worst_s;
      console.log(`n = 3 worst over the hidden state: ${r.projection} after ${r.worst_s} s`);
      if (!/^0 of \d+ points break/.test(r.projection)) fail(`the certified n = 3 law breaks a condition in the projection: ${r.projection}`);
    }
    figures[`n = ${n} reactor: Alt+S → law on screen (s)`] = r.law_s;
    figures[`n = ${n} reactor: Alt+S → certificate (s)`] = r.verdict_s;
    console.log(`n = ${n} Alt+S: u+ = ${r.synthesis}; law after ${r.law_s} s, certificate ${r.certificate} after ${r.verdict_s} s`);
    if (!r.synthesis || r.synthesis.startsWith("error")) fail(`n = ${n} synthesis failed in the browser: ${r.synthesis}`);
    if (r.certificate !== "certified") fail(`the n = ${n} law was not certified in the browser: ${r.certificate}`);
    // The shipped law is what the CLI's default synthesis writes: the browser finds the same.
    const shipped = source.match(/^u_plus = \["(.*)"\]$/m)[1];
    if (r.synthesis !== shipped) fail(`the browser's n = ${n} law differs from the CLI's: ${r.synthesis} vs ${shipped}`);
    if (r.states !== String(n)) fail(`the n = ${n} page shows ${r.states} states`);
  }
  // The projection mode for a weaker law: half the reactor's cooling. The slice's (x1, x3)
  // plane hides x2; Alt+W shows where some hidden x2 breaks condition 1.
  {
    const source = readFileSync(resolve(dist, "../assets/scenarios/cstr_consecutive.toml"), "utf8");
    const law = source.match(/^u_plus = \["(.*)"\]$/m)[1];
    const weak = source.replace(/^u_plus = \[.*\]$/m, `u_plus = ["0.5*(${law})"]`);
    const p = await newPage();
    await p.goto(base + "#scenario=" + encodeURIComponent(weak), { waitUntil: "load" });
    await waitFor(p, "analysis", (v) => v.startsWith("3 states"), 0, "the weak reactor", 90000);
    await p.mouse.click(p.viewportSize().width / 2, p.viewportSize().height - 15);
    const from = await p.evaluate(() => performance.now());
    await p.keyboard.press("Alt+KeyW");
    await waitFor(p, "projection", (v) => v.includes("cells proved"), from, "the weak law's projection", 120000);
    await sleep(1000);
    writeFileSync(join(out, "browser-worst-weak.png"), await p.screenshot());
    const d = await p.evaluate(() => ({ ...document.body.dataset }));
    await p.close();
    console.log(`weak law, worst over the hidden state: ${d.projection}; conditions ${d.conditions}`);
    const broken = Number((d.projection.match(/^(\d+) of/) || [])[1]);
    if (!(broken > 0)) fail(`the weaker law should break a condition for some hidden state: ${d.projection}`);
    if (d.conditions !== "fails") fail(`the weaker law's conditions should fail, got ${d.conditions}`);
  }
  // An edit cancels stale work at once: another preset while the n = 4 synthesis (seconds
  // of one worker call) runs. The worker on the stale synthesis is stopped and a fresh one
  // analyses the new system, whose panels then come in about the time of a first load
  // instead of after the synthesis.
  {
    const source = readFileSync(resolve(dist, "../assets/scenarios/cstr_jacketed.toml"), "utf8");
    const p = await newPage(SPEED_VIEWPORT);
    await p.goto(base + "#scenario=" + encodeURIComponent(source.replace(/^u_plus = \[.*\]$/m, 'u_plus = ["0"]')), { waitUntil: "load" });
    await waitFor(p, "conditions", (v) => v === "holds" || v === "fails", 0, "the n = 4 reactor", 90000);
    await p.mouse.click(SPEED_VIEWPORT.width / 2, SPEED_VIEWPORT.height - 15);
    await p.keyboard.press("Alt+KeyS");
    await sleep(1500);
    const still = await p.evaluate(() => document.body.dataset.synthesis ?? "");
    const from = await p.evaluate(() => { location.hash = "#preset=example1"; return performance.now(); });
    let shown = null;
    const started = Date.now();
    while (Date.now() - started < 30000 && shown === null) {
      await p.mouse.move(SPEED_VIEWPORT.width / 2 + Math.random() * 20, SPEED_VIEWPORT.height / 2);
      await sleep(50);
      const log = (await perf(p)).log;
      shown = firstAt(log, "conditions", (v) => v === "holds" || v === "fails", from);
      if (shown !== null && (await p.evaluate(() => document.body.dataset.states)) !== "2") shown = null;
    }
    const d = await p.evaluate(() => ({ ...document.body.dataset }));
    await p.close();
    if (shown === null) fail(`the preset after a running synthesis never showed its conditions (${JSON.stringify(d)})`);
    const secs = Math.round(shown - from) / 1000;
    figures["a preset while the n = 4 synthesis runs → its conditions (s)"] = secs;
    console.log(`a preset during the n = 4 synthesis (synthesis then: "${still.slice(0, 40)}"): conditions after ${secs} s; ${d.workers}`);
    if (!d.analysis.startsWith("2 states, Example 1")) fail(`after the switch the heatmap shows ${d.analysis}`);
    if (!/[1-9]\d* restarted/.test(d.workers ?? "")) fail(`no worker was stopped on the stale synthesis: ${d.workers}`);
    if (secs > 3) fail(`the preset's conditions came ${secs} s after the switch (the stale synthesis was waited for)`);
  }
  writeFileSync(join(out, "browser-figures.json"), JSON.stringify(figures, null, 2) + "\n");
  console.log(`figures: ${JSON.stringify(figures)}`);
  console.log("browser smoke test passed");
} finally {
  if (browser) await browser.close();
  server.kill();
}
