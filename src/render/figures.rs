//! A scenario's figure set: the playground set up for the scenario, each view drawn as the
//! app's Export draws it (PNG through [`Headless`] or SVG) with its data beside it, and the
//! manifest.

use std::path::Path;

use crate::core::model::scenario::Scenario;
use crate::ui::views::design::DesignAction;
use crate::ui::{Playground, Synchronous};

use super::manifest::MANIFEST;
use super::{Format, Headless, Manifest, RenderError, RenderOptions, View};

/// Renders a scenario's views into `out` with a fresh adapter.
pub fn render_scenario(
    sc: &Scenario,
    out: &Path,
    opts: &RenderOptions,
) -> Result<Manifest, RenderError> {
    let mut h = Headless::new()?;
    render_with(&mut h, sc, out, opts)
}

/// Renders with an existing adapter (the `figures` command reuses one for all scenarios).
pub fn render_with(
    h: &mut Headless,
    sc: &Scenario,
    out: &Path,
    opts: &RenderOptions,
) -> Result<Manifest, RenderError> {
    std::fs::create_dir_all(out).map_err(|source| RenderError::CreateDir {
        path: out.to_path_buf(),
        source,
    })?;
    let mut lap = Lap::from_env();
    let mut pg = playground(sc, opts)?;
    lap.done("setup (compile, analysis, pair)");
    let mut files = Vec::new();
    for view in drawing_order(&opts.views) {
        if view == View::Certificate {
            certify(&mut pg, opts.certify_secs, &mut lap);
        }
        files.extend(write_view(h, &mut pg, view, out, opts, &mut lap)?);
    }
    let manifest = Manifest::of(sc, &pg, h, files, opts)?;
    let json = serde_json::to_string_pretty(&manifest).map_err(RenderError::Json)?;
    write(out, MANIFEST, json.into_bytes())?;
    Ok(manifest)
}

/// The playground for `sc`, analysed, with the one pair the figures show.
fn playground(sc: &Scenario, opts: &RenderOptions) -> Result<Playground, RenderError> {
    let mut pg = Playground::with_scenario(sc);
    if pg.model.system.is_none() {
        return Err(RenderError::Compile(format!("{:?}", pg.editor.error)));
    }
    if let Some(t) = opts.t_end {
        pg.editor.t_end = t;
    }
    let first = sc.pairs.first();
    let x0 = opts.x0.clone().or_else(|| first.map(|p| p.x0.clone()));
    let y0 = opts.y0.clone().or_else(|| first.map(|p| p.y0.clone()));
    if let (Some(x0), Some(y0)) = (&x0, &y0) {
        pg.keep_only_pair(x0, y0);
    }
    pg.poll(&Synchronous);
    Ok(pg)
}

/// The views asked for, the certificate last (so the plain heatmap is drawn without boxes).
fn drawing_order(views: &[View]) -> Vec<View> {
    let mut views = views.to_vec();
    views.sort_by_key(|v| *v == View::Certificate);
    views
}

/// Runs the certificate (once) so that the heatmap can show its boxes.
fn certify(pg: &mut Playground, time_limit_secs: f64, lap: &mut Lap) {
    if pg.model.design.certificate.is_some() {
        return;
    }
    pg.design.time_limit_secs = time_limit_secs;
    pg.design_action(DesignAction::Certify, &Synchronous);
    while pg.model.design.certifier.is_some() {
        pg.poll(&Synchronous);
    }
    lap.done("certificate");
}

/// Draws one view (in a fresh egui context, as the app's Export does) and writes its figure
/// and its CSV; returns the two file names.
fn write_view(
    h: &mut Headless,
    pg: &mut Playground,
    view: View,
    out: &Path,
    opts: &RenderOptions,
    lap: &mut Lap,
) -> Result<[String; 2], RenderError> {
    pg.poll(&Synchronous);
    let size = egui::vec2(opts.width as f32, opts.height as f32);
    let fig = match view {
        View::Certificate => pg.figure_titled(
            view.tab(),
            "interval certificate on C_d: green certified, amber undecided, purple failing",
            size,
            opts.scale,
        ),
        _ => pg.figure(view.tab(), size, opts.scale),
    };
    let (file, bytes) = match opts.format {
        Format::Png => {
            let (rgba, size) = h.rasterize(&fig)?;
            (
                format!("{}.png", view.name()),
                crate::ui::figure::encode_png(&rgba, size).map_err(RenderError::Png)?,
            )
        }
        Format::Svg => (format!("{}.svg", view.name()), fig.to_svg().into_bytes()),
    };
    write(out, &file, bytes)?;
    lap.done(&format!("{} figure", view.name()));
    let csv = format!("{}.csv", view.name());
    write(out, &csv, super::view_data_csv(pg, view).into_bytes())?;
    lap.done(&format!("{} csv", view.name()));
    Ok([file, csv])
}

/// Writes `out/file`.
fn write(out: &Path, file: &str, bytes: Vec<u8>) -> Result<(), RenderError> {
    let path = out.join(file);
    std::fs::write(&path, bytes).map_err(|source| RenderError::Write { path, source })
}

/// Timings of the steps on stderr, when `CONTRACTION_LAB_TIMING` is set.
struct Lap {
    on: bool,
    clock: web_time::Instant,
}

impl Lap {
    fn from_env() -> Self {
        Self {
            on: std::env::var_os("CONTRACTION_LAB_TIMING").is_some(),
            clock: web_time::Instant::now(),
        }
    }

    /// Says how long `what` took (since the last lap).
    fn done(&mut self, what: &str) {
        if self.on {
            eprintln!(
                "  {what}: {:.0} ms",
                self.clock.elapsed().as_secs_f64() * 1e3
            );
        }
        self.clock = web_time::Instant::now();
    }
}
