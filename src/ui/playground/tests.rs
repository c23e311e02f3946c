//! The playground's own tests: frames, workers, the pending edit and its adoption.

use std::sync::Arc;

use super::poll::FIRST_MAP_POINTS;
use super::*;
use crate::core::verify::certify::Verdict;
use crate::jobs::Background;
use crate::jobs::Resumable as _;
use crate::jobs::analysis::AnalysisJob;
use crate::ui::NoPlatform;
use crate::ui::Platform;

#[test]
fn without_threads_the_analysis_advances_over_frames() {
    let mut pg = Playground::default();
    assert!(pg.model.analysis.is_none());
    let mut frames = 0;
    while pg.busy() && frames < 100_000 {
        pg.poll(&NoPlatform);
        frames += 1;
    }
    assert!(frames > 1, "the jobs were split over frames");
    assert!(pg.model.analysis.is_some());
    let checked = pg
        .model
        .conditions
        .as_ref()
        .expect("the conditions were checked");
    assert!(checked.report.holds);
    let direct = crate::core::analysis::check_conditions(&checked.system, 161);
    assert_eq!(
        checked.report, direct,
        "in slices, the same report as in one go"
    );
}

/// Workers that answer at once, in this process, with the workers' own code.
struct InProcessWorkers;

struct Answered(Option<Result<Vec<u8>, String>>);

impl crate::jobs::Reply for Answered {
    fn take(&mut self) -> Option<Result<Vec<u8>, String>> {
        self.0.take()
    }
}

impl Platform for InProcessWorkers {
    fn spawn(&self, _job: Box<dyn FnOnce() + Send>) -> bool {
        false
    }
    fn workers(&self) -> usize {
        3
    }
    fn post(&self, request: &crate::jobs::Request) -> Option<Box<dyn crate::jobs::Reply>> {
        // Through JSON, as a worker receives it.
        let json = serde_json::to_string(request).ok()?;
        Some(Box::new(Answered(Some(crate::jobs::serve_json(&json)))))
    }
}

/// Runs the playground's background work to the end on a platform.
fn settle(pg: &mut Playground, platform: &dyn Platform) {
    for _ in 0..100_000 {
        if !pg.busy() {
            return;
        }
        pg.poll(platform);
    }
    panic!("the background work did not finish");
}

#[test]
fn workers_give_the_analysis_and_conditions_of_this_thread_bit_for_bit() {
    for stem in ["example1", "three_state", "van_der_pol"] {
        let sc = crate::core::model::shipped::shipped(stem);
        let (mut here, mut remote) = (
            Playground::with_scenario(&sc),
            Playground::with_scenario(&sc),
        );
        settle(&mut here, &NoPlatform);
        settle(&mut remote, &InProcessWorkers);
        let first = remote.model.analysis.as_ref().unwrap();
        assert_eq!(
            (first.mu_open.nx, first.mu_open.ny),
            (FIRST_MAP_POINTS, FIRST_MAP_POINTS),
            "{stem}: with workers the first map is coarse"
        );
        // c̄ changed without recompiling: the worker rebuilds the system from its
        // scenario, which carries the new c̄.
        here.set_c_bar(0.9);
        remote.set_c_bar(0.9);
        settle(&mut here, &NoPlatform);
        settle(&mut remote, &InProcessWorkers);
        // The same window at the same resolution on both.
        for pg in [&mut here, &mut remote] {
            let (slice, _, _) = pg.model.requested.clone().unwrap();
            pg.request(slice, 320, 240);
        }
        settle(&mut here, &NoPlatform);
        settle(&mut remote, &InProcessWorkers);
        let (a, b) = (here.model.analysis.unwrap(), remote.model.analysis.unwrap());
        let bits = |g: &crate::core::analysis::Grid| {
            g.values.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        };
        for (x, y) in [
            (&a.mu_open, &b.mu_open),
            (&a.mu_plus, &b.mu_plus),
            (&a.mu_minus, &b.mu_minus),
            (&a.h, &b.h),
        ] {
            assert_eq!((x.nx, x.ny), (320, 240));
            assert!(bits(x) == bits(y), "{stem}: a map differs");
        }
        assert_eq!(a.sigma, b.sigma, "{stem}");
        assert_eq!(a.nullclines, b.nullclines, "{stem}");
        let (c, d) = (
            here.model.conditions.unwrap(),
            remote.model.conditions.unwrap(),
        );
        assert_eq!(c.report, d.report, "{stem}: the conditions differ");
    }
}

#[test]
fn a_worker_proves_the_certificate_this_thread_proves() {
    use crate::ui::views::design::DesignAction;
    // A certified 3-state design, and a gain too weak for Example 1 (a counterexample).
    let weak = {
        let mut sc = crate::core::model::shipped::shipped("example1");
        sc.u_plus = Some(vec!["-5*x2".into()]);
        sc
    };
    for sc in [
        crate::core::model::shipped::shipped("three_state_two_norm"),
        weak,
    ] {
        let certify = |platform: &dyn Platform| {
            let mut pg = Playground::with_scenario(&sc);
            settle(&mut pg, platform);
            pg.design_action(DesignAction::Certify, platform);
            let on_worker = pg
                .model
                .design
                .certifier
                .as_ref()
                .is_some_and(|bg| bg.job().is_none());
            settle(&mut pg, platform);
            let cert = pg.model.design.certificate.clone().expect("a certificate");
            (on_worker, cert)
        };
        let (here_on_worker, here) = certify(&NoPlatform);
        let (remote_on_worker, remote) = certify(&InProcessWorkers);
        assert!(!here_on_worker && remote_on_worker, "{}", sc.name);
        assert_ne!(here.verdict, Verdict::Undecided, "{}", sc.name);
        assert_eq!(here.verdict, remote.verdict, "{}", sc.name);
        assert_eq!(here.boxes, remote.boxes, "{}: the same leaves", sc.name);
        assert_eq!(here.counterexample, remote.counterexample, "{}", sc.name);
        assert_eq!(here.obstacles, remote.obstacles, "{}", sc.name);
    }
}

#[test]
fn a_worker_gives_the_worst_over_the_hidden_states_of_this_thread() {
    let sc = crate::core::model::shipped::shipped("cstr_consecutive");
    let project = |platform: &dyn Platform| {
        let mut pg = Playground::with_scenario(&sc);
        settle(&mut pg, platform);
        let slice = pg.model.analysis.as_ref().unwrap().slice.clone();
        for _ in 0..100_000 {
            // The heatmap asks for it every frame it shows it.
            pg.model.want_projection = Some((slice.clone(), 48, 40));
            pg.poll(platform);
            if pg.model.projection.is_some() && !pg.busy() {
                break;
            }
        }
        let w = pg.model.projection.clone().expect("a projection");
        assert!(Arc::ptr_eq(&w.system, pg.model.system.as_ref().unwrap()));
        w
    };
    let (here, remote) = (project(&NoPlatform), project(&InProcessWorkers));
    let bits =
        |g: &crate::core::analysis::Grid| g.values.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    let (a, b) = (&here.projection, &remote.projection);
    assert_eq!((a.open.nx, a.open.ny), (48, 40));
    assert!(bits(&a.open) == bits(&b.open) && bits(&a.plus) == bits(&b.plus));
    assert!(bits(&a.minus) == bits(&b.minus));
    assert_eq!((&a.open_at, &a.closed_at), (&b.open_at, &b.closed_at));
    assert_eq!(here.proved, remote.proved);
    assert!(
        here.proved_cells() > 0,
        "the certified law has proved cells"
    );
}

#[test]
fn the_metric_search_runs_on_a_worker_and_apply_puts_p_into_the_norm() {
    use crate::ui::views::design::DesignAction;
    let sc = crate::core::model::shipped::shipped("three_state_two_norm");
    let search = |platform: &dyn Platform| {
        let mut pg = Playground::with_scenario(&sc);
        settle(&mut pg, platform);
        pg.design_action(DesignAction::Metric, platform);
        settle(&mut pg, platform);
        let m = pg
            .model
            .design
            .metric
            .clone()
            .expect("a result")
            .expect("a metric");
        (pg, m)
    };
    let (_, here) = search(&NoPlatform);
    let (mut pg, remote) = search(&InProcessWorkers);
    assert_eq!(here, remote, "the worker's metric is this thread's");
    assert!(remote.check.holds, "{remote:?}");
    pg.design_action(DesignAction::ApplyMetric, &InProcessWorkers);
    let sys = pg.model.system.clone().unwrap();
    assert_eq!(sys.scenario.measure.metric.as_ref(), Some(&remote.p));
    assert_eq!(
        sys.scenario.measure.norm,
        crate::core::model::measure::NormKind::Two
    );
}

/// Polls `pg` once, then until `done` holds. How many frames a worker's answer takes to be
/// taken in is the machine's, not the playground's: an answer whose reading took long is
/// finished in the next frame (see `Background::poll`), which on a loaded machine makes a
/// single frame too few.
fn poll_until(pg: &mut Playground, platform: &dyn Platform, done: impl Fn(&Playground) -> bool) {
    let deadline = web_time::Instant::now() + std::time::Duration::from_secs(120);
    pg.poll(platform);
    while !done(pg) {
        assert!(
            web_time::Instant::now() < deadline,
            "the answer was not taken in"
        );
        pg.poll(platform);
    }
}

/// A keystroke in the editor as the frame sees it: the field changed, the edit waits.
fn type_f(pg: &mut Playground, component: usize, text: &str, platform: &dyn Platform) {
    edit_f(pg, component, text, platform, false);
}

/// An edit of f made with the pointer `held` (a slider dragged) or not.
fn edit_f(pg: &mut Playground, i: usize, text: &str, platform: &dyn Platform, held: bool) {
    pg.editor.f[i] = text.into();
    pg.model.edit.since = Some(0.0);
    pg.model.edit.preview_due = true;
    pg.preview_edit(platform, held);
}

/// Workers, and a GPU that counts the previews it is asked for.
struct WorkersAndGpu(std::cell::Cell<usize>);

impl Platform for WorkersAndGpu {
    fn spawn(&self, _job: Box<dyn FnOnce() + Send>) -> bool {
        false
    }
    fn workers(&self) -> usize {
        InProcessWorkers.workers()
    }
    fn post(&self, request: &crate::jobs::Request) -> Option<Box<dyn crate::jobs::Reply>> {
        InProcessWorkers.post(request)
    }
    fn gpu_heatmap(
        &self,
        _request: &crate::ui::GpuHeatmapRequest<'_>,
    ) -> Option<Result<egui::TextureId, String>> {
        self.0.set(self.0.get() + 1);
        Some(Ok(egui::TextureId::User(7)))
    }
}

/// Workers that fail every request (a trapped wasm instance).
struct Broken;

impl Platform for Broken {
    fn spawn(&self, _job: Box<dyn FnOnce() + Send>) -> bool {
        false
    }
    fn workers(&self) -> usize {
        2
    }
    fn post(&self, _request: &crate::jobs::Request) -> Option<Box<dyn crate::jobs::Reply>> {
        Some(Box::new(Answered(Some(Err("trapped".into())))))
    }
}

#[test]
fn an_analysis_asked_ahead_of_a_failing_worker_is_given_up_and_asked_afresh() {
    let mut pg = Playground::default();
    settle(&mut pg, &Broken);
    type_f(&mut pg, 1, "x2^2 - 5*x2", &Broken);
    assert!(pg.model.edit.prefetch.is_some());
    pg.poll(&Broken);
    assert!(
        pg.model.edit.prefetch.is_none(),
        "not computed in this thread's frames while typing"
    );
    pg.rebuild();
    settle(&mut pg, &Broken);
    let sys = pg.model.system.clone().unwrap();
    let a = pg.model.analysis.as_ref().unwrap();
    assert!(Arc::ptr_eq(&a.system, &sys));
    assert_eq!(a.system.scenario.f[1], "x2^2 - 5*x2");
}

#[test]
fn a_preset_opened_while_an_edit_waits_replaces_the_edit() {
    let mut pg = Playground::default();
    settle(&mut pg, &InProcessWorkers);
    type_f(&mut pg, 1, "x2^2 - 5*x2", &InProcessWorkers);
    let generation = pg.model.system_generation;
    pg.load(&crate::core::model::shipped::shipped("van_der_pol"));
    assert!(
        pg.model.edit.since.is_none(),
        "nothing is left to adopt after the pause"
    );
    assert!(pg.model.edit.prefetch.is_none());
    assert_eq!(pg.model.system_generation, generation + 1);
    settle(&mut pg, &InProcessWorkers);
    let a = pg.model.analysis.as_ref().unwrap();
    assert!(Arc::ptr_eq(&a.system, pg.model.system.as_ref().unwrap()));
    assert_eq!(a.system.scenario.name, "Van der Pol oscillator");
}

#[test]
fn where_workers_compute_a_typed_edit_is_asked_ahead_and_a_held_slider_is_previewed() {
    let platform = WorkersAndGpu(std::cell::Cell::new(0));
    let mut pg = Playground::default();
    settle(&mut pg, &platform);
    edit_f(&mut pg, 1, "x2^2 - 5*x2", &platform, false);
    assert!(pg.model.edit.prefetch.is_some() && pg.model.edit.preview.is_none());
    assert_eq!(platform.0.get(), 0, "no shader is built for a keystroke");
    edit_f(&mut pg, 1, "x2^2 - 4*x2", &platform, true);
    assert!(
        pg.model.edit.prefetch.is_none(),
        "nothing is asked ahead for a drag"
    );
    assert!(pg.model.edit.preview.is_some());
    assert_eq!(platform.0.get(), 1);
}

#[test]
fn a_pending_edit_is_analysed_while_it_waits_and_adopted_with_its_analysis() {
    let mut pg = Playground::default();
    settle(&mut pg, &InProcessWorkers);
    let before = pg.model.system.clone().unwrap();
    type_f(&mut pg, 1, "x2^2 - 5*", &InProcessWorkers);
    assert!(
        pg.model.edit.prefetch.is_none(),
        "half-typed input is not analysed"
    );
    type_f(&mut pg, 1, "x2^2 - 5*x2", &InProcessWorkers);
    assert!(
        pg.model.edit.prefetch.is_some(),
        "the compiled edit is asked for"
    );
    // The frames of the pause take the answer in, and the system stays the old one.
    poll_until(&mut pg, &InProcessWorkers, |pg| {
        pg.model
            .edit
            .prefetch
            .as_ref()
            .is_none_or(|p| matches!(p.analysis, pending::Ahead::Answered(_)))
    });
    assert!(
        Arc::ptr_eq(pg.model.system.as_ref().unwrap(), &before),
        "the edit waits: the system on screen is still the old one"
    );
    assert!(
        pg.model
            .analysis
            .as_ref()
            .is_some_and(|a| Arc::ptr_eq(&a.system, &before)),
        "the heatmap still shows the system on screen"
    );
    pg.rebuild();
    let sys = pg.model.system.clone().unwrap();
    assert_eq!(sys.scenario.f[1], "x2^2 - 5*x2");
    let a = pg.model.analysis.clone().expect("an analysis");
    assert!(
        Arc::ptr_eq(&a.system, &sys),
        "the adopting frame has the edit's own analysis, without a poll"
    );
    assert!(
        pg.model.analysis_job.is_none() && !pg.model.analysis_due,
        "nothing is asked again"
    );
    // The same maps as the edited scenario's analysis asked for afresh.
    let mut fresh = AnalysisJob::new(
        Arc::clone(&sys),
        a.slice.clone(),
        a.mu_open.nx,
        a.mu_open.ny,
    );
    while !fresh.advance(f64::INFINITY) {}
    let fresh = fresh.finish();
    assert_eq!(a.mu_open.values, fresh.mu_open.values);
    assert_eq!(a.mu_plus.values, fresh.mu_plus.values);
    assert_eq!(a.h.values, fresh.h.values);
    // Adopted before its answer was taken in (Enter right after the keystroke): the
    // asked analysis is the running one, and the next frame has it.
    type_f(&mut pg, 1, "x2^2 - 3*x2", &InProcessWorkers);
    pg.rebuild();
    let sys = pg.model.system.clone().unwrap();
    assert!(pg.model.analysis_job.is_some() && !pg.model.analysis_due);
    poll_until(&mut pg, &InProcessWorkers, |pg| {
        pg.model.analysis_job.is_none()
    });
    let a = pg.model.analysis.as_ref().unwrap();
    assert!(Arc::ptr_eq(&a.system, &sys));
    assert_eq!(a.system.scenario.f[1], "x2^2 - 3*x2");
}

#[test]
fn an_edit_that_changed_after_its_analysis_was_asked_for_is_analysed_afresh() {
    let mut pg = Playground::default();
    settle(&mut pg, &InProcessWorkers);
    type_f(&mut pg, 1, "x2^2 - 5*x2", &InProcessWorkers);
    assert!(pg.model.edit.prefetch.is_some());
    // Changed again, and adopted before its own look-ahead (Enter in the same frame).
    pg.editor.f[1] = "x2^2 - 9*x2".into();
    pg.rebuild();
    assert!(
        pg.model.edit.prefetch.is_none(),
        "the look-ahead went with the adoption"
    );
    let sys = pg.model.system.clone().unwrap();
    assert_eq!(sys.scenario.f[1], "x2^2 - 9*x2");
    assert!(
        pg.model
            .analysis
            .as_ref()
            .is_none_or(|a| !Arc::ptr_eq(&a.system, &sys)),
        "no analysis of another edit is shown as this one's"
    );
    settle(&mut pg, &InProcessWorkers);
    let a = pg.model.analysis.as_ref().unwrap();
    assert!(Arc::ptr_eq(&a.system, &sys));
    assert_eq!(a.system.scenario.f[1], "x2^2 - 9*x2");
    // Without workers nothing is asked ahead: typing stays light.
    let mut here = Playground::default();
    settle(&mut here, &NoPlatform);
    type_f(&mut here, 1, "x2^2 - 5*x2", &NoPlatform);
    assert!(here.model.edit.prefetch.is_none());
}

#[test]
fn a_failing_worker_hands_the_job_back_to_this_thread() {
    let mut pg = Playground::default();
    settle(&mut pg, &Broken);
    assert!(pg.model.analysis.is_some());
    assert!(pg.model.conditions.as_ref().is_some_and(|c| c.report.holds));
}

#[test]
fn an_edit_drops_the_running_check_of_the_replaced_system() {
    let mut pg = Playground::default();
    for _ in 0..10_000 {
        pg.poll(&NoPlatform);
        if pg.model.conditions_job.is_some() {
            break;
        }
    }
    assert!(
        pg.model.analysis.is_some(),
        "the check starts after the analysis"
    );
    assert!(pg.model.conditions_job.is_some(), "the check started");
    let old = pg.model.system.clone().unwrap();
    pg.set_c_bar(0.7);
    pg.poll(&NoPlatform);
    let tag = pg.model.conditions_job.as_ref().map(Background::tag);
    assert!(
        tag.is_none_or(|t| t == pg.model.system_generation),
        "the replaced system's check is gone"
    );
    settle(&mut pg, &NoPlatform);
    let checked = pg.model.conditions.as_ref().unwrap();
    assert!(!Arc::ptr_eq(&checked.system, &old));
    assert_eq!(checked.report.c_bar, 0.7);
}
