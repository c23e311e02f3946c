//! The headless renderer: real wgpu offscreen rendering (lavapipe in CI) of Example 1's
//! views, checked as images: sizes, non-blank, non-uniform, deterministic, and the manifest.

use std::path::Path;

use contraction_lab::core::model::shipped::shipped;
use contraction_lab::render::{self, RenderOptions, View};

fn decode(path: &Path) -> (Vec<u8>, u32, u32) {
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = dec.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    buf.truncate(info.buffer_size());
    (buf, info.width, info.height)
}

/// Standard deviation of luminance and the number of distinct colours.
fn stats(rgba: &[u8]) -> (f64, usize) {
    let lum: Vec<f64> = rgba
        .chunks(4)
        .map(|p| 0.299 * p[0] as f64 + 0.587 * p[1] as f64 + 0.114 * p[2] as f64)
        .collect();
    let mean = lum.iter().sum::<f64>() / lum.len() as f64;
    let sd = (lum.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / lum.len() as f64).sqrt();
    let mut colours: Vec<u32> = rgba
        .chunks(4)
        .map(|p| u32::from_le_bytes([p[0], p[1], p[2], p[3]]))
        .collect();
    colours.sort_unstable();
    colours.dedup();
    (sd, colours.len())
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("cl-render-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn example1_renders_every_view_with_data_and_manifest() {
    let out = tmp("all");
    let sc = shipped("example1");
    let opts = RenderOptions {
        width: 640,
        height: 420,
        scale: 1.5,
        ..RenderOptions::default()
    };
    let m = render::render_scenario(&sc, &out, &opts).expect("an adapter (lavapipe in CI) renders");
    assert_eq!(m.scenario, sc.name);
    assert_eq!(m.norm, "1");
    assert!((m.c_bar - 2.0).abs() < 1e-12);
    assert!(m.conditions.holds);
    assert!(!m.adapter.is_empty());
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["scenario"], sc.name.as_str());
    for v in View::ALL {
        let png = out.join(format!("{}.png", v.name()));
        let (rgba, w, h) = decode(&png);
        assert_eq!((w, h), (960, 630), "{}", v.name());
        let (sd, colours) = stats(&rgba);
        assert!(sd > 10.0, "{} looks blank (luminance sd {sd})", v.name());
        assert!(
            colours > 50,
            "{} looks uniform ({colours} colours)",
            v.name()
        );
        assert!(out.join(format!("{}.csv", v.name())).exists());
        assert!(
            manifest["files"]
                .as_array()
                .unwrap()
                .iter()
                .any(|f| f == &format!("{}.png", v.name()))
        );
    }
    // The heatmap data is the μ map: first row (x2 = −10) is −4 in every column.
    let csv = std::fs::read_to_string(out.join("heatmap.csv")).unwrap();
    let row: Vec<f64> = csv
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    assert!(
        (row[1] + 10.0).abs() < 1e-9 && (row[2] + 4.0).abs() < 1e-12,
        "{row:?}"
    );
    // The certificate view proved the paper's design on all of C_d.
    assert_eq!(manifest["certificate"]["verdict"], "certified");
    let leaves = std::fs::read_to_string(out.join("certificate.csv")).unwrap();
    assert!(leaves.starts_with("x1_lo,x2_lo,x1_hi,x2_hi,verdict,depth"));
    assert!(leaves.lines().skip(1).all(|l| l.contains(",certified,")));
}

#[test]
fn rendering_is_deterministic() {
    let sc = shipped("example1");
    let opts = RenderOptions {
        views: vec![View::Heatmap, View::Decay],
        width: 500,
        height: 360,
        ..RenderOptions::default()
    };
    let (a, b) = (tmp("det-a"), tmp("det-b"));
    render::render_scenario(&sc, &a, &opts).unwrap();
    render::render_scenario(&sc, &b, &opts).unwrap();
    for v in ["heatmap", "decay"] {
        let (pa, _, _) = decode(&a.join(format!("{v}.png")));
        let (pb, _, _) = decode(&b.join(format!("{v}.png")));
        let differing = pa
            .chunks(4)
            .zip(pb.chunks(4))
            .filter(|(x, y)| x.iter().zip(y.iter()).any(|(p, q)| p.abs_diff(*q) > 2))
            .count();
        assert!(
            differing <= 10,
            "{v}: {differing} pixels differ between two renders"
        );
    }
}

#[test]
fn unknown_view_is_an_error() {
    assert!(render::parse_views("heatmap,bogus").is_err());
    assert_eq!(
        render::parse_views("all").unwrap().len(),
        render::View::ALL.len()
    );
}

#[test]
fn the_apps_software_export_matches_the_wgpu_render_of_the_same_figure() {
    // One Figure, two rasterisers: the app's export (software, any platform) and render's
    // (egui-wgpu). They differ only in antialiasing and blending details: the mean
    // per-channel difference stays under 3/255 and 95% of pixels are within 24/255 (measured on lavapipe: 0.2–1.1 and 97.9–99.8%).
    use contraction_lab::ui::{Playground, Synchronous, Tab};
    let mut pg = Playground::default();
    pg.poll(&Synchronous);
    let mut gpu = render::Headless::new().expect("an adapter (lavapipe in CI)");
    for tab in [Tab::Heatmap, Tab::Phase, Tab::Decay, Tab::Time] {
        let fig = pg.figure(tab, egui::vec2(640.0, 420.0), 1.0);
        let (soft, size_soft) = fig.rasterize();
        let (hard, size_hard) = gpu.rasterize(&fig).unwrap();
        assert_eq!(size_soft, size_hard);
        let diffs: Vec<u8> = soft
            .iter()
            .zip(&hard)
            .map(|(a, b)| a.abs_diff(*b))
            .collect();
        let mean = diffs.iter().map(|d| *d as f64).sum::<f64>() / diffs.len() as f64;
        let close = soft
            .chunks(4)
            .zip(hard.chunks(4))
            .filter(|(a, b)| a.iter().zip(*b).all(|(x, y)| x.abs_diff(*y) <= 24))
            .count() as f64
            / (soft.len() / 4) as f64;
        eprintln!(
            "{tab:?}: mean difference {mean:.3}/255, {:.2}% of pixels within 24/255",
            100.0 * close
        );
        assert!(mean < 3.0, "{tab:?}: mean difference {mean}");
        assert!(close > 0.95, "{tab:?}: {close} of pixels within 24/255");
        let (sd, colours) = stats(&soft);
        assert!(
            sd > 5.0 && colours > 50,
            "{tab:?}: the software image has content"
        );
    }
}

#[test]
fn svg_figures_carry_the_plot_as_vector_shapes_and_text() {
    let out = tmp("svg");
    let opts = RenderOptions {
        views: vec![View::Heatmap, View::Decay, View::Time],
        format: render::Format::Svg,
        ..RenderOptions::default()
    };
    let m = render::render_scenario(&shipped("example1"), &out, &opts).unwrap();
    for v in ["heatmap", "decay", "time"] {
        let file = format!("{v}.svg");
        assert!(m.files.contains(&file));
        let svg = std::fs::read_to_string(out.join(&file)).unwrap();
        assert!(svg.starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\""));
        assert!(svg.trim_end().ends_with("</svg>"));
        assert!(svg.contains("<polyline"), "{v}: lines are vector paths");
        assert!(svg.contains("Example 1"), "{v}: the title is text");
    }
    let heatmap = std::fs::read_to_string(out.join("heatmap.svg")).unwrap();
    assert!(
        heatmap.contains("<image") && heatmap.contains("data:image/png;base64,"),
        "the map is an embedded image"
    );
    assert!(
        heatmap.contains(">x1</text>") && heatmap.contains(">x2</text>"),
        "axis labels are text"
    );
}

/// The rectangle a text shape covers (a rotated y-axis title included).
fn text_rect(t: &egui::epaint::TextShape) -> egui::Rect {
    let r = t.galley.rect.translate(t.pos.to_vec2());
    if t.angle.abs() < 1e-3 {
        r
    } else {
        // Rotated by −90° about its position: width goes up, height goes right.
        egui::Rect::from_min_max(
            egui::pos2(t.pos.x, t.pos.y - r.width()),
            egui::pos2(t.pos.x + r.height(), t.pos.y),
        )
    }
}

fn text_shapes(fig: &contraction_lab::ui::figure::Figure) -> Vec<(String, egui::Rect)> {
    fig.shapes
        .iter()
        .filter_map(|cs| match &cs.shape {
            // What shows of it: its rectangle within its clip rectangle.
            egui::Shape::Text(t) if !t.galley.text().trim().is_empty() => Some((
                t.galley.text().to_string(),
                text_rect(t).intersect(cs.clip_rect),
            )),
            _ => None,
        })
        .collect()
}

#[test]
fn axes_barely_labelled_every_figure_labels_four_ticks_per_axis_with_both_ends() {
    use contraction_lab::ui::plotctl::drawn_ticks;
    use contraction_lab::ui::{Playground, Synchronous, Tab};
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 11, "{files:?}");
    // The sizes the tests, the report (900×600) and render's default (900×640) draw each
    // figure at.
    let sizes = |tab: Tab| -> Vec<egui::Vec2> {
        let mut v = vec![
            egui::vec2(640.0, 420.0),
            egui::vec2(900.0, 600.0),
            egui::vec2(900.0, 640.0),
        ];
        if matches!(tab, Tab::Heatmap | Tab::Decay) {
            v.push(egui::vec2(500.0, 360.0));
        }
        if tab == Tab::Heatmap {
            v.extend([egui::vec2(700.0, 500.0), egui::vec2(800.0, 560.0)]);
        }
        v
    };
    for file in &files {
        let text = std::fs::read_to_string(file).unwrap();
        let sc = contraction_lab::core::model::scenario::Scenario::from_toml(&text).unwrap();
        let mut pg = Playground::with_scenario(&sc);
        pg.poll(&Synchronous);
        for tab in [Tab::Heatmap, Tab::Phase, Tab::Decay, Tab::Time] {
            for size in sizes(tab) {
                let what = format!("{} {tab:?} {size:?}", file.display());
                let fig = pg.figure(tab, size, 1.0);
                let plots = drawn_ticks(&fig.ctx);
                let want = if tab == Tab::Time { 3 } else { 1 };
                assert_eq!(plots.len(), want, "{what}: {plots:?}");
                let texts = text_shapes(&fig);
                let svg = fig.to_svg();
                let page = egui::Rect::from_min_size(egui::Pos2::ZERO, size);
                for p in &plots {
                    let all: Vec<_> = p.labels.iter().flatten().collect();
                    for (axis, labels) in p.labels.iter().enumerate() {
                        let [lo, hi] = p.range[axis];
                        // x(t) and u(t) share H(t)'s time axis, labelled under H(t).
                        if axis == 0 && tab == Tab::Time && p.plot != "time-h" {
                            assert!(labels.is_empty(), "{what} {}: {labels:?}", p.plot);
                            continue;
                        }
                        assert!(
                            labels.len() >= 4,
                            "{what} {} axis {axis}: {labels:?}",
                            p.plot
                        );
                        for end in [lo, hi] {
                            assert!(
                                labels.iter().any(|l| l.value == end),
                                "{what} {} axis {axis}: no label at the end {end}: {labels:?}",
                                p.plot
                            );
                        }
                    }
                    for (i, a) in all.iter().enumerate() {
                        assert!(page.contains_rect(a.rect), "{what}: {a:?} off the page");
                        // Drawn: a text shape of the label at its place (the PNG), and an SVG
                        // text element.
                        assert!(
                            texts.iter().any(|(t, r)| *t == a.text && *r == a.rect),
                            "{what}: {a:?} not drawn"
                        );
                        assert!(
                            svg.contains(&format!(">{}</text>", a.text)),
                            "{what}: {a:?} not in the SVG"
                        );
                        for b in &all[i + 1..] {
                            assert!(
                                !a.rect.intersects(b.rect),
                                "{what} {}: {a:?} overlaps {b:?}",
                                p.plot
                            );
                        }
                        // Nor does a tick label overlap any other text of the figure.
                        for (t, r) in &texts {
                            if *r == a.rect && *t == a.text {
                                continue;
                            }
                            assert!(
                                !r.is_positive() || !r.shrink(0.5).intersects(a.rect),
                                "{what} {}: {a:?} overlaps the text {t:?} at {r:?}",
                                p.plot
                            );
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn render_params_draws_the_plane_of_a_ranged_scenario_and_the_explanation_without_ranges() {
    let sc = contraction_lab::core::model::scenario::Scenario::from_toml(crate::ui::params::RANGED)
        .unwrap();
    let opts = RenderOptions {
        views: vec![View::Params],
        ..Default::default()
    };
    let out = tmp("params-ranged");
    let m = render::render_scenario(&sc, &out, &opts).unwrap();
    assert_eq!(m.files, ["params.png", "params.csv", "manifest.json"]);
    let csv = std::fs::read_to_string(out.join("params.csv")).unwrap();
    // Every cell of the default 16 × 16 plane is decided in the figure, with its verdict.
    assert_eq!(csv.lines().count(), 1 + 16 * 16);
    assert!(csv.contains("certified") && csv.contains("counterexample"));
    let (rgba, _, _) = decode(&out.join("params.png"));
    let (_, colours) = stats(&rgba);
    assert!(colours > 10, "a map, not a blank figure");
    // `all` keeps the view for a scenario without ranges: the figure is the explanation
    // and the CSV is empty.
    let out = tmp("params-none");
    let m = render::render_scenario(&shipped("example1"), &out, &opts).unwrap();
    assert_eq!(m.files, ["params.png", "params.csv", "manifest.json"]);
    assert_eq!(std::fs::read_to_string(out.join("params.csv")).unwrap(), "");
    assert!(render::parse_views("all").unwrap().contains(&View::Params));
}
