//! The GPU μ map (`render::GpuMap`, the shader `analysis::wgsl` generates) against the CPU's
//! f64 maps, on whatever wgpu adapter there is (lavapipe in CI): every shipped scenario in
//! the open and the closed loop, random systems of the language in every norm with and
//! without weights, and the image's colours. The documented tolerance is
//! `GPU_TOLERANCE × (1 + the largest absolute row sum of the weighted Jacobians)`.

use contraction_lab::core::analysis::wgsl::GPU_TOLERANCE;
use contraction_lab::core::analysis::{Slice, mu_map};
use contraction_lab::core::model::scenario::Scenario;
use contraction_lab::core::model::system::{Loop, System};
use contraction_lab::render::{GpuMap, GpuMaps, MapStyle};
use contraction_lab::ui::colormap::diverging;
use proptest::prelude::*;

const LOOPS: [Loop; 3] = [Loop::Open, Loop::Plus, Loop::Minus];

fn gpu() -> GpuMap {
    GpuMap::new().expect("an adapter (lavapipe in CI)")
}

/// The browser's path where it has no WebGPU: OpenGL ES held to WebGL2's limits.
fn webgl2_like() -> GpuMap {
    GpuMap::webgl2_like().expect("an OpenGL ES adapter (Mesa's llvmpipe through EGL in CI)")
}

/// What a comparison found.
#[derive(Debug, Default)]
struct Agreement {
    /// Values compared (points × loops, and H).
    compared: usize,
    /// Of those, the ones outside the tolerance: (loop, ix, iy, cpu, gpu, tolerance).
    outside: Vec<(usize, usize, usize, f64, f64, f64)>,
    /// Points left out: not finite in f64, beyond f32's comfortable range, or within f32's
    /// reach of a kink (where the f64 map itself jumps).
    left_out: usize,
}

/// The largest absolute row sum of W J W⁻¹ over the three loops at x, and whether μ jumps
/// within a few f32 ulps of x (a kink of abs/min/max/sat/sign or an H-like branch).
fn scale_and_kink(sys: &System, x: &[f64], mu: &[f64; 3]) -> (f64, bool) {
    let n = sys.n;
    let mut ev = sys.evaluator();
    let (mut j, mut t) = (vec![0.0; n * n], vec![0.0; n * n]);
    let mut scale = 0.0f64;
    for l in LOOPS {
        ev.jacobian(l, x, &mut j);
        sys.norm.transform(&j, n, &mut t);
        for row in t.chunks(n) {
            scale = scale.max(row.iter().map(|v| v.abs()).sum());
        }
    }
    let tol = GPU_TOLERANCE * (1.0 + scale);
    let mut kink = false;
    for k in 0..n {
        for sgn in [-1.0, 1.0] {
            let mut y = x.to_vec();
            y[k] += sgn * 1e-5 * (1.0 + x[k].abs());
            for (i, l) in LOOPS.into_iter().enumerate() {
                ev.jacobian(l, &y, &mut j);
                let m = sys.norm.mu(&j, n);
                kink |= !m.is_finite() || (m - mu[i]).abs() > 0.5 * tol;
            }
        }
    }
    (scale, kink)
}

/// |a − b| ≤ tol, false for NaN.
fn within(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

/// Compares the GPU's maps (and a typed H) with the CPU's on an nx×ny grid of `slice`.
fn agreement(sys: &System, slice: &Slice, maps: &GpuMaps) -> Agreement {
    let (nx, ny) = (maps.nx, maps.ny);
    let cpu: Vec<Vec<f64>> = LOOPS
        .iter()
        .map(|&l| mu_map(sys, l, slice, nx, ny).values)
        .collect();
    let gpu = [&maps.open, &maps.plus, &maps.minus];
    let mut ev = sys.evaluator();
    let mut out = Agreement::default();
    for iy in 0..ny {
        for ix in 0..nx {
            let i = iy * nx + ix;
            let x = slice.state_at(ix, iy, nx, ny);
            let mu = [cpu[0][i], cpu[1][i], cpu[2][i]];
            let (scale, kink) = scale_and_kink(sys, &x, &mu);
            if mu.iter().any(|v| !v.is_finite()) || scale.is_nan() || scale >= 1e6 || kink {
                out.left_out += 1;
                continue;
            }
            let tol = GPU_TOLERANCE * (1.0 + scale);
            for k in 0..3 {
                out.compared += 1;
                let g = f64::from(gpu[k][i]);
                if !within(g, mu[k], tol) {
                    out.outside.push((k, ix, iy, mu[k], g, tol));
                }
            }
            if !sys.auto_switching() {
                let h = ev.h_value(&x);
                let g = f64::from(maps.h[i]);
                let tol = GPU_TOLERANCE * (1.0 + h.abs());
                out.compared += 1;
                if h.is_finite() && !within(g, h, tol) {
                    out.outside.push((3, ix, iy, h, g, tol));
                }
            }
        }
    }
    out
}

/// The image is the diverging colour of the GPU's own shown values, upside down (its first
/// row the window's top): within one 8-bit level (f32 against f64 in the eased ramp).
fn assert_colours(sys: &System, maps: &GpuMaps, style: MapStyle) {
    let (nx, ny) = (maps.nx, maps.ny);
    for iy in 0..ny {
        for ix in 0..nx {
            let i = iy * nx + ix;
            let mu = if style.closed {
                if maps.h[i] > 0.0 {
                    maps.plus[i]
                } else {
                    maps.minus[i]
                }
            } else {
                maps.open[i]
            };
            let want = diverging(f64::from(mu + sys.c_bar() as f32), style.scale);
            let p = ((ny - 1 - iy) * nx + ix) * 4;
            let got = &maps.rgba[p..p + 4];
            let close = [want.r(), want.g(), want.b(), 255]
                .iter()
                .zip(got)
                .all(|(a, b)| a.abs_diff(*b) <= 1);
            assert!(
                close,
                "{}: colour at ({ix}, {iy}) of μ + c̄ = {}: {got:?}, want {want:?}",
                sys.scenario.name,
                mu + sys.c_bar() as f32
            );
        }
    }
}

fn scenario_slice(sys: &System) -> Slice {
    let mut slice = Slice::from_system(sys);
    if sys.n >= 2 {
        (slice.ax, slice.ay) = (0, 1);
        slice.x = sys.scenario.range(0);
        slice.y = sys.scenario.range(1);
    }
    slice
}

#[test]
fn the_gpu_map_of_every_shipped_scenario_is_the_cpu_map_in_f32() {
    assert_every_scenario(&mut gpu());
}

#[test]
fn on_opengl_es_with_webgl2_limits_the_gpu_map_of_every_shipped_scenario_is_the_cpu_map() {
    let mut gpu = webgl2_like();
    assert_eq!(gpu.backend, "Gl", "{}", gpu.adapter_name);
    assert_every_scenario(&mut gpu);
}

/// Every shipped scenario's maps, open and closed loop, against the CPU's; their colours.
fn assert_every_scenario(gpu: &mut GpuMap) {
    let mut paths: Vec<_> = std::fs::read_dir("assets/scenarios")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    paths.sort();
    assert!(paths.len() >= 10);
    for path in paths {
        let sc = Scenario::from_toml(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let sys = System::new(&sc).unwrap();
        let slice = scenario_slice(&sys);
        // Not square, and odd: a transposed or clipped grid shows.
        let (nx, ny) = (77, 53);
        for closed in [false, true] {
            let style = MapStyle { closed, scale: 1.5 };
            let maps = gpu.map(&sys, &slice, nx, ny, style).unwrap();
            let a = agreement(&sys, &slice, &maps);
            assert!(
                a.outside.is_empty(),
                "{}: {} of {} values outside the tolerance, e.g. {:?}",
                path.display(),
                a.outside.len(),
                a.compared,
                &a.outside[..a.outside.len().min(4)]
            );
            assert!(
                a.compared >= 3 * nx * ny * 9 / 10,
                "{}: only {} values compared ({} points left out)",
                path.display(),
                a.compared,
                a.left_out
            );
            assert_colours(&sys, &maps, style);
        }
    }
}

#[test]
fn a_new_window_reuses_the_pipeline_and_moves_the_map() {
    // The same shader text over two windows: the second map is the CPU's over the second
    // window (the pipeline is kept; the coordinates are inputs, not constants).
    let text = std::fs::read_to_string("assets/scenarios/example1.toml").unwrap();
    let sys = System::new(&Scenario::from_toml(&text).unwrap()).unwrap();
    let mut gpu = gpu();
    let style = MapStyle {
        closed: false,
        scale: 2.0,
    };
    let mut slice = scenario_slice(&sys);
    for built in 1..=2 {
        let maps = gpu.map(&sys, &slice, 40, 30, style).unwrap();
        let a = agreement(&sys, &slice, &maps);
        assert!(
            a.outside.is_empty() && a.compared > 0,
            "{} of {} outside, e.g. {:?}",
            a.outside.len(),
            a.compared,
            &a.outside[..a.outside.len().min(4)]
        );
        assert_eq!(
            gpu.pipelines_built(),
            1,
            "map {built}: one pipeline for both windows"
        );
        slice.x = [slice.x[0] + 0.7, slice.x[1] * 0.5 + 0.3];
        slice.base.iter_mut().for_each(|b| *b += 0.25);
    }
}

/// Random expressions in the states: smooth functions, kinks, and divisions by 1 + a² (the
/// tolerance is relative to the Jacobian's size, so no intermediate may dwarf it).
fn expr(n: usize) -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        (0..n).prop_map(|i| format!("x{}", i + 1)),
        (-3.0f64..3.0).prop_map(|c| format!("({c:.3})")),
    ];
    leaf.prop_recursive(3, 16, 2, |inner| {
        prop_oneof![
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a} + {b})")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a} - {b})")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a} * {b})")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a}) / (1 + ({b})^2)")),
            (inner.clone(), 0i32..4).prop_map(|(a, k)| format!("({a})^{k}")),
            inner.clone().prop_map(|a| format!("sin({a})")),
            inner.clone().prop_map(|a| format!("cos({a})")),
            inner.clone().prop_map(|a| format!("exp(sat({a}))")),
            inner.clone().prop_map(|a| format!("abs({a})")),
            inner.clone().prop_map(|a| format!("tanh({a})")),
            inner.clone().prop_map(|a| format!("atan({a})")),
            inner.clone().prop_map(|a| format!("sqrt(1 + ({a})^2)")),
            inner.clone().prop_map(|a| format!("ln(1 + ({a})^2)")),
            inner.clone().prop_map(|a| format!("sinh(sat({a}))")),
            inner.clone().prop_map(|a| format!("cosh(sat({a}))")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("max({a}, {b})")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("min({a}, {b})")),
            (inner.clone(), inner).prop_map(|(a, b)| format!("({a}) * sign({b})")),
        ]
    })
}

/// A random n-state scenario: f, one input with a random law, a norm (diagonal weights
/// sometimes), a typed H sometimes, a random region.
fn random_scenario() -> impl Strategy<Value = String> {
    (2usize..=4).prop_flat_map(|n| {
        (
            proptest::collection::vec(expr(n), n),
            expr(n),
            prop_oneof![Just("1"), Just("2"), Just("inf")],
            proptest::option::of(proptest::collection::vec(0.3f64..3.0, n)),
            proptest::option::of(expr(n)),
            proptest::collection::vec((-3.0f64..1.0, 0.5f64..3.0), n),
        )
            .prop_map(move |(f, u, norm, weights, h, region)| {
                let states: Vec<String> = (1..=n).map(|i| format!("\"x{i}\"")).collect();
                let f: Vec<String> = f
                    .iter()
                    .enumerate()
                    .map(|(i, e)| format!("\"-x{} + {e}\"", i + 1))
                    .collect();
                let g: Vec<String> = (0..n)
                    .map(|i| if i == n - 1 { "[\"1\"]" } else { "[\"0\"]" }.to_string())
                    .collect();
                let weights = weights
                    .map(|w| format!("weights = {w:?}\n"))
                    .unwrap_or_default();
                let h = h.map(|h| format!("switching = \"{h}\"\n")).unwrap_or_default();
                let region: String = region
                    .iter()
                    .enumerate()
                    .map(|(i, (lo, w))| format!("x{} = [{lo:.3}, {:.3}]\n", i + 1, lo + w))
                    .collect();
                format!(
                    "states = [{}]\nf = [{}]\ng = [{}]\nu_plus = [\"{u}\"]\n{h}[measure]\nnorm = \"{norm}\"\nc_bar = 0.5\n{weights}[region]\n{region}",
                    states.join(", "),
                    f.join(", "),
                    g.join(", ")
                )
            })
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Random systems of the language in every norm: the GPU's μ of the three loops and a
    /// typed H agree with the CPU's within the documented tolerance at every point away
    /// from kinks, on a random slice.
    #[test]
    fn the_gpu_map_of_random_systems_is_the_cpu_map_in_f32(
        text in random_scenario(),
        axes in (0usize..4, 0usize..4),
        nx in 9usize..40,
        ny in 9usize..40,
    ) {
        let sc = Scenario::from_toml(&text).expect(&text);
        let sys = System::new(&sc).expect(&text);
        let mut slice = Slice::from_system(&sys);
        (slice.ax, slice.ay) = (axes.0 % sys.n, axes.1 % sys.n);
        slice.x = sc.range(slice.ax);
        slice.y = sc.range(slice.ay);
        for mut gpu in [gpu(), webgl2_like()] {
            let maps = gpu.map(&sys, &slice, nx, ny, MapStyle { closed: true, scale: 1.0 }).expect(&text);
            let a = agreement(&sys, &slice, &maps);
            let on = &gpu.backend;
            prop_assert!(a.outside.is_empty(), "{on}: {text}\n{} of {} outside, e.g. {:?}", a.outside.len(), a.compared, &a.outside[..a.outside.len().min(4)]);
            prop_assert!(a.compared > 0, "{on}: {text}: nothing compared");
        }
    }
}

/// A platform that runs jobs at once and draws GPU heatmaps by `GpuMap` (read back into an
/// egui texture), recording each.
struct GpuPlatform {
    map: std::cell::RefCell<GpuMap>,
    ctx: std::cell::RefCell<Option<egui::Context>>,
    textures: std::cell::RefCell<Vec<egui::TextureHandle>>,
    drawn: std::cell::RefCell<Vec<(std::sync::Arc<System>, Slice, GpuMaps)>>,
}

impl contraction_lab::ui::Platform for GpuPlatform {
    fn spawn(&self, job: Box<dyn FnOnce() + Send>) -> bool {
        job();
        true
    }

    fn gpu_heatmap(
        &self,
        r: &contraction_lab::ui::GpuHeatmapRequest<'_>,
    ) -> Option<Result<egui::TextureId, String>> {
        let ctx = self.ctx.borrow().clone()?;
        let style = MapStyle {
            closed: r.closed,
            scale: r.scale,
        };
        let maps = match self
            .map
            .borrow_mut()
            .map(r.system, r.slice, r.nx, r.ny, style)
        {
            Ok(m) => m,
            Err(e) => return Some(Err(e.to_string())),
        };
        let image = egui::ColorImage::from_rgba_unmultiplied([r.nx, r.ny], &maps.rgba);
        let texture = ctx.load_texture("gpu preview", image, egui::TextureOptions::NEAREST);
        let id = texture.id();
        self.textures.borrow_mut().push(texture);
        let sys = std::sync::Arc::new(r.system.clone());
        self.drawn.borrow_mut().push((sys, r.slice.clone(), maps));
        Some(Ok(id))
    }

    fn gpu_name(&self) -> Option<String> {
        Some("the test's GPU".into())
    }
}

/// Van der Pol in a playground drawn by a [`GpuPlatform`], 50 ms a frame.
fn van_der_pol_on_the_gpu() -> (
    std::rc::Rc<GpuPlatform>,
    egui_kittest::Harness<'static, contraction_lab::ui::Playground>,
) {
    use contraction_lab::ui::Playground;
    let platform = std::rc::Rc::new(GpuPlatform {
        map: std::cell::RefCell::new(gpu()),
        ctx: Default::default(),
        textures: Default::default(),
        drawn: Default::default(),
    });
    let text = std::fs::read_to_string("assets/scenarios/van_der_pol.toml").unwrap();
    let sc = Scenario::from_toml(&text).unwrap();
    let p = std::rc::Rc::clone(&platform);
    let mut h = egui_kittest::Harness::builder()
        .with_size(egui::vec2(1400.0, 900.0))
        .with_step_dt(0.05)
        .build_ui_state(
            move |ui, pg: &mut Playground| {
                p.ctx.replace(Some(ui.ctx().clone()));
                pg.ui(ui, &*p);
            },
            Playground::with_scenario(&sc),
        );
    h.run_steps(4);
    (platform, h)
}

#[test]
fn a_slider_held_by_the_pointer_is_previewed_and_adopted_on_release() {
    use egui_kittest::kittest::Queryable;
    let (platform, mut h) = van_der_pol_on_the_gpu();
    let mu_of = |s: &System| s.scenario.params["mu"].value;
    let adopted = mu_of(h.state().model.system.as_ref().unwrap());
    let rect = h
        .get_by_role_and_label(egui::accesskit::Role::Slider, "mu")
        .rect();
    let from = rect.center();
    h.hover_at(from);
    h.step();
    h.drag_at(from);
    h.step();
    h.hover_at(from + egui::vec2(0.2 * rect.width(), 0.0));
    h.step();
    // Held ten times the pause: the preview stays, nothing is adopted.
    let frames = (10.0 * contraction_lab::ui::EDIT_PAUSE_SECS / 0.05) as usize;
    h.run_steps(frames);
    let pg = h.state();
    let preview = pg
        .model
        .edit
        .preview
        .as_ref()
        .expect("a preview while held");
    let dragged = mu_of(&preview.system);
    assert!(dragged > adopted, "the drag moved mu ({dragged})");
    assert_eq!(mu_of(pg.model.system.as_ref().unwrap()), adopted);
    assert_eq!(platform.drawn.borrow().len(), 1, "one map for one change");
    // Released: adopted at once (the pause has passed), the analysis is the dragged value's.
    h.drop_at(from + egui::vec2(0.2 * rect.width(), 0.0));
    h.run_steps(12);
    let pg = h.state();
    assert!(pg.model.edit.preview.is_none());
    assert_eq!(mu_of(pg.model.system.as_ref().unwrap()), dragged);
    assert_eq!(mu_of(&pg.model.analysis.as_ref().unwrap().system), dragged);
}

#[test]
fn a_dragged_parameter_slider_redraws_the_heatmap_on_the_gpu_before_the_edit_is_adopted() {
    use egui_kittest::kittest::Queryable;
    let (platform, mut h) = van_der_pol_on_the_gpu();
    let k_of = |s: &System| s.scenario.params["k"].value;
    let adopted = k_of(h.state().model.system.as_ref().unwrap());
    assert_eq!(adopted, 4.0);
    assert!(platform.drawn.borrow().is_empty(), "no edit, no preview");
    // Three steps of the slider, one frame each: every frame draws the edit on the GPU.
    for step in 1..=3 {
        h.get_by_role_and_label(egui::accesskit::Role::Slider, "k")
            .focus();
        h.key_press(egui::Key::ArrowRight);
        h.step();
        let pg = h.state();
        let preview = pg
            .model
            .edit
            .preview
            .as_ref()
            .expect("a preview while the edit waits");
        let k = k_of(&preview.system);
        assert!(
            k > adopted,
            "step {step}: the preview is of the edit (k = {k})"
        );
        assert_eq!(
            k_of(pg.model.system.as_ref().unwrap()),
            adopted,
            "not adopted yet"
        );
        let truth: std::collections::BTreeMap<_, _> = pg.panel_truth().into_iter().collect();
        assert_eq!(
            truth["heatmap-preview"],
            "2 states, Van der Pol oscillator, on the test's GPU"
        );
        let drawn = platform.drawn.borrow();
        assert_eq!(drawn.len(), step, "one GPU map per changed frame");
        let (sys, slice, maps) = drawn.last().unwrap();
        assert_eq!(k_of(sys), k);
        let a = agreement(sys, slice, maps);
        assert!(
            a.outside.is_empty() && a.compared > 0,
            "{} outside",
            a.outside.len()
        );
    }
    // A parameter's new value is a new input, not new shader text: one pipeline for all.
    assert_eq!(platform.map.borrow().pipelines_built(), 1);
    // After the pause the edit is adopted: the preview goes, the analysis is the edit's.
    h.run_steps(12);
    let pg = h.state();
    assert!(pg.model.edit.preview.is_none());
    let k = k_of(pg.model.system.as_ref().unwrap());
    assert!(k > adopted);
    let truth: std::collections::BTreeMap<_, _> = pg.panel_truth().into_iter().collect();
    assert_eq!(truth["heatmap-preview"], "none");
    assert_eq!(k_of(&pg.model.analysis.as_ref().unwrap().system), k);
}
