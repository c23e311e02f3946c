//! The panel truth: what every panel shows, as key/value pairs published through
//! [`Platform::report`] (on the web, `data-*` on `<body>`, which the browser test reads).

use std::sync::Arc;

use super::Playground;
use crate::core::model::system::System;
use crate::ui::Platform;

impl Playground {
    /// What each panel shows, as key/value pairs (published through [`Platform::report`];
    /// on the web, `data-*` attributes on `<body>`, which the browser test reads): the system
    /// on screen and its generation, whether the analysis, conditions and pair shown are for
    /// it, their verdicts, the certificate and the last synthesis.
    pub fn panel_truth(&self) -> Vec<(&'static str, String)> {
        let m = &self.model;
        let current = |s: &Arc<System>| m.system.as_ref().is_some_and(|c| Arc::ptr_eq(c, s));
        let mut out = vec![
            (
                "scenario",
                m.system
                    .as_ref()
                    .map_or(String::new(), |s| s.scenario.name.clone()),
            ),
            ("states", m.system.as_ref().map_or(0, |s| s.n).to_string()),
            ("system-generation", m.system_generation.to_string()),
            // What the status line says (an error among others).
            ("status", m.status.clone()),
            // The field of the system on screen, so that an edit can be seen adopted.
            (
                "f",
                m.system
                    .as_ref()
                    .map_or(String::new(), |s| s.scenario.f.join("; ")),
            ),
        ];
        let analysis = match &m.analysis {
            None => "none".to_string(),
            Some(a) if !current(&a.system) => "updating".into(),
            // With the generation it is for: an analysis that is already there when an edit
            // is adopted changes nothing else here.
            Some(a) => format!(
                "{} states, {}, {}×{}, generation {}",
                a.system.n, a.system.scenario.name, a.mu_open.nx, a.mu_open.ny, m.system_generation
            ),
        };
        let conditions = match &m.conditions {
            None => "none".to_string(),
            Some(c) if !current(&c.system) => "updating".into(),
            Some(c) => if c.report.holds { "holds" } else { "fails" }.into(),
        };
        out.push(("analysis", analysis));
        // Where a worker's analysis spent its time (the browser test prints it).
        let timing = m.analysis.as_ref().and_then(|a| {
            a.worker_secs.map(|w| {
                format!(
                    "answer {:.0} ms after the request, {:.0} ms of it in the worker; decoded in {:.0} ms",
                    a.map_secs * 1e3,
                    w * 1e3,
                    a.decode_secs * 1e3
                )
            })
        });
        out.push(("analysis-timing", timing.unwrap_or_default()));
        let preview = m.edit.preview.as_ref().map_or("none".to_string(), |p| {
            format!(
                "{} states, {}, on {}",
                p.system.n, p.system.scenario.name, p.gpu
            )
        });
        out.push(("heatmap-preview", preview));
        out.push(("conditions", conditions));
        out.push(("pairs", m.pairs.list.len().to_string()));
        let pair = match m.pair() {
            None => "none".to_string(),
            Some(p) if !current(&p.system) => "updating".into(),
            Some(p) => format!(
                "x0={:?} y0={:?} bound={}",
                p.starts[0],
                p.starts[1],
                match p.closed.1.violated_at {
                    Some(t) => format!("violated at t={t}"),
                    None => "holds".into(),
                }
            ),
        };
        out.push(("pair", pair));
        let certificate =
            if m.design.certifier.is_some() || m.design.certify_when_analysed.is_some() {
                "running".to_string()
            } else {
                m.design
                    .certificate
                    .as_ref()
                    .map_or("none".into(), |c| c.verdict.as_str().to_string())
            };
        out.push(("certificate", certificate));
        let projection = match &m.projection {
            _ if m.projection_job.is_some() => "running".to_string(),
            None => "none".into(),
            Some(w) if !current(&w.system) => "updating".into(),
            Some(w) => format!(
                "{} of {} points break condition 1 or 2, {} of {} cells proved",
                w.breaking(),
                w.projection.open.values.len(),
                w.proved_cells(),
                w.proved.len()
            ),
        };
        out.push(("projection", projection));
        out.extend(self.params_truth());
        out
    }

    /// The Parameters view's map: its axes, cells per axis, the cells decided and their
    /// verdicts, and whether it is done ("none" without uncertain parameters, "updating"
    /// while the map is of a replaced system).
    fn params_truth(&self) -> Vec<(&'static str, String)> {
        use crate::core::verify::certify::Verdict;
        let m = &self.model;
        let Some(map) = &m.sweep else {
            return [
                "params-axes",
                "params-cells",
                "params-decided",
                "params-certified",
            ]
            .into_iter()
            .chain(["params-refuted", "params-undecided"])
            .map(|k| (k, String::new()))
            .chain([("params-done", "none".to_string())])
            .collect();
        };
        let current = m
            .system
            .as_ref()
            .is_some_and(|s| Arc::ptr_eq(s, &map.system));
        let done = match (&map.plane, current, map.done()) {
            (Err(e), _, _) => format!("error: {e}"),
            (_, false, _) => "updating".into(),
            (_, true, done) => done.to_string(),
        };
        vec![
            ("params-axes", format!("{} × {}", map.spec.x, map.spec.y)),
            ("params-cells", map.spec.cells.to_string()),
            ("params-decided", map.decided().to_string()),
            (
                "params-certified",
                map.count(Verdict::Certified).to_string(),
            ),
            (
                "params-refuted",
                map.count(Verdict::Counterexample).to_string(),
            ),
            (
                "params-undecided",
                map.count(Verdict::Undecided).to_string(),
            ),
            ("params-done", done),
        ]
    }

    /// Sends what changed in [`Self::panel_truth`] since the last frame.
    pub(super) fn publish(&mut self, platform: &dyn Platform) {
        for (key, value) in self.panel_truth() {
            if self.model.published.get(key) != Some(&value) {
                platform.report(key, &value);
                self.model.published.insert(key, value);
            }
        }
    }
}
