//! Robustness of a switched design.
//!
//! - A disturbance |w| ≤ w̄ on input channel k (`[disturbance]`): while x(t) and y(t) stay in
//!   C_d, contraction at rate c in the scenario's norm gives, for x disturbed and y nominal,
//!   |x(t) − y(t)| ≤ e^{−ct}|x₀ − y₀| + (w̄ G / c)(1 − e^{−ct}) with G ≥ sup_{C_d} |g_k(x)|
//!   (the norm of g's column k), which [`gain_bound`] encloses by intervals. [`disturbed`]
//!   is the scenario with w added to u± on channel k, for the simulator.
//! - A mis-measured H: if the switch sees H + e with a constant bias |e| ≤ η, it switches on
//!   {H = −e} instead of Σ, so u⁺ may act where H ≥ −η, u⁻ where H ≤ η, and the jump
//!   condition 3 must hold wherever that surface may lie (|H| ≤ η). [`rate_under_error`]
//!   proves a lower bound on the rate that still holds, by interval branch-and-bound over
//!   C_d (no rate at all where condition 3 cannot be proved in the band), and
//!   [`measurement_margin`] tabulates it. A time-varying error is not covered.

use crate::core::expr::Graph;
use crate::core::expr::interval::{Decoration, Interval};
use crate::core::model::measure::NormKind;
use crate::core::model::scenario::{DisturbanceSpec, Scenario};
use crate::core::model::system::System;
use crate::core::verify::certify::jump_outputs;
use crate::core::verify::enclosure::{
    Enclosed, Enclosure, MeasureForm, max_of, measure_form, narrow_to_level,
};
use crate::core::verify::measure_expressions::{
    mu_branches, switching_branches, weighted_covector, weighted_vector,
};
use crate::core::verify::rank_one::rank_one_nonpositive;

/// Why a robustness figure could not be computed.
#[derive(Debug, thiserror::Error)]
pub enum RobustError {
    /// The automatic H is not available as expressions for this norm and size.
    #[error("{0}")]
    Certify(#[from] crate::core::verify::error::CertifyError),
    /// A disturbance on an input that does not exist.
    #[error("the disturbance's input `{0}` is not one of the scenario's inputs")]
    Input(String),
    /// η must be a number ≥ 0.
    #[error("the measurement error bound η must be a finite number ≥ 0, not {0}")]
    Eta(f64),
}

/// The disturbance of a scenario, resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct Disturbance {
    /// Input channel index.
    pub input: usize,
    /// w̄.
    pub bound: f64,
    /// How the disturbed pair is driven.
    pub signal: String,
    /// Seed of the random signal.
    pub seed: u64,
}

impl Disturbance {
    /// The scenario's `[disturbance]`, if any.
    pub fn of(sc: &Scenario) -> Result<Option<Self>, RobustError> {
        let Some(DisturbanceSpec {
            input,
            bound,
            signal,
            seed,
        }) = &sc.disturbance
        else {
            return Ok(None);
        };
        let k = sc
            .inputs
            .iter()
            .position(|i| i == input)
            .ok_or_else(|| RobustError::Input(input.clone()))?;
        Ok(Some(Self {
            input: k,
            bound: *bound,
            signal: signal.clone(),
            seed: *seed,
        }))
    }

    /// The disturbance as an expression of the state: w̄ sin(a·x + φ) with a and φ drawn
    /// from the seed (a_i a few periods over C_d's side i), or ±w̄. |w| ≤ w̄ everywhere.
    pub fn expression(&self, sc: &Scenario) -> String {
        let num = |v: f64| format!("{v:?}");
        match self.signal.as_str() {
            "plus" => format!("({})", num(self.bound)),
            "minus" => format!("({})", num(-self.bound)),
            _ => {
                let mut state = self.seed ^ 0x2545_F491_4F6C_DD1D;
                let mut next = move || {
                    state = state
                        .wrapping_mul(6_364_136_223_846_793_005)
                        .wrapping_add(1_442_695_040_888_963_407);
                    (state >> 11) as f64 / (1u64 << 53) as f64
                };
                let region = sc.region_box();
                let terms: Vec<String> = sc
                    .states
                    .iter()
                    .zip(&region)
                    .map(|(name, [lo, hi])| {
                        let width = (hi - lo).abs().max(1e-9);
                        let a = std::f64::consts::TAU * (0.5 + 2.5 * next()) / width;
                        format!("{}*{name}", num(a))
                    })
                    .collect();
                let phase = std::f64::consts::TAU * next();
                format!(
                    "({}*sin({} + {}))",
                    num(self.bound),
                    terms.join(" + "),
                    num(phase)
                )
            }
        }
    }
}

/// The scenario with the disturbance added to u⁺ and u⁻ on its channel (H unchanged: the
/// switch does not know w).
pub fn disturbed(sc: &Scenario, d: &Disturbance) -> Scenario {
    let w = d.expression(sc);
    let mut out = sc.clone();
    let add = |u: &Option<Vec<String>>| -> Option<Vec<String>> {
        let mut u = u.clone().unwrap_or_else(|| vec!["0".into(); sc.m()]);
        if let Some(e) = u.get_mut(d.input) {
            *e = format!("({e}) + {w}");
        }
        Some(u)
    };
    out.u_plus = add(&sc.u_plus);
    out.u_minus = add(&sc.u_minus);
    // Not for the disturbed copy: its H must stay the nominal one.
    out.disturbance = None;
    out
}

/// A rigorous upper bound of sup over C_d of |g_k(x)| in the system's norm (|W g_k|_p for a
/// weighted norm): interval enclosures on a grid of boxes covering C_d.
pub fn gain_bound(sys: &System, input: usize) -> f64 {
    let n = sys.n;
    let sym = sys.symbolic();
    let mut graph: Graph = sym.graph.clone();
    let col: Vec<_> = (0..n).map(|r| sym.g[r][input]).collect();
    let wcol = weighted_vector(&mut graph, &sys.norm, &col);
    // Over C_d × P: the gain holds for every value of the uncertain parameters.
    let region = sys.certify_box();
    let dims = region.len();
    let enc = Enclosure::new(&mut graph, &wcol, dims);
    // About 2500 boxes whatever the dimension (one per axis beyond 11).
    let per_axis = (2500f64.powf(1.0 / dims as f64).floor() as usize).max(1);
    let mut e = Enclosed::default();
    let mut sup = 0.0f64;
    let total = per_axis.pow(dims as u32);
    for k in 0..total {
        let mut rest = k;
        let bx: Vec<Interval> = region
            .iter()
            .map(|[lo, hi]| {
                let i = rest % per_axis;
                rest /= per_axis;
                // Box i's upper end is box i + 1's lower end (the same float): no gaps.
                let edge = |j: usize| {
                    if j == per_axis {
                        *hi
                    } else {
                        lo + (hi - lo) * j as f64 / per_axis as f64
                    }
                };
                Interval::new(edge(i), edge(i + 1))
            })
            .collect();
        enc.enclose(&bx, &mut e);
        if e.weakest(0..n) == Decoration::Undefined {
            return f64::INFINITY;
        }
        let abs: Vec<Interval> = e.values[..n].iter().map(|v| v.abs()).collect();
        let norm = match sys.norm.kind {
            NormKind::One => abs.iter().copied().fold(Interval::point(0.0), |a, b| a + b),
            NormKind::Inf => max_of(&abs),
            NormKind::Two => abs
                .iter()
                .map(|v| *v * *v)
                .fold(Interval::point(0.0), |a, b| a + b)
                .sqrt(),
        };
        sup = sup.max(norm.hi);
    }
    sup
}

/// The tube around y(t) that a disturbed x(t) stays in: e^{−ct} d₀ + (w̄ G / c)(1 − e^{−ct}),
/// for the rate c the certificate proves ([`tube_rate`]); +∞ where no positive rate is.
pub fn tube(d0: f64, c: f64, wbar: f64, gain: f64, t: f64) -> f64 {
    if c.is_nan() || c <= 0.0 {
        return f64::INFINITY;
    }
    let decay = (-c * t).exp();
    decay * d0 + wbar * gain / c * (1.0 - decay)
}

/// The rate a tube may use: the one the default certificate proves, c̄ − δ (not c̄: the
/// conditions are proved with δ of slack, and the tube's radius w̄ G / c grows as c shrinks).
pub fn tube_rate(sys: &System) -> f64 {
    sys.c_bar() - crate::core::verify::certify::CertifyOptions::default().delta
}

/// A proved lower bound of the contraction rate when H is mis-measured by at most η: the
/// rate c(η) = −max(sup μ(∂F⁺/∂x) over {H > −η}, sup μ(∂F⁻/∂x) over {H < η}) on C_d, by
/// best-first interval branch-and-bound with at most `max_boxes` boxes. μ2 for n ≥ 3 uses
/// the smaller of the certificate's λmax enclosure and Gershgorin's bound (upper bounds, so
/// the rate stays a lower bound).
pub fn rate_under_error(sys: &System, eta: f64, max_boxes: usize) -> Result<f64, RobustError> {
    if !(eta.is_finite() && eta >= 0.0) {
        return Err(RobustError::Eta(eta));
    }
    let q = MarginQuantities::new(sys)?;
    Ok(q.rate(sys, eta, max_boxes))
}

/// The quantities of the margin, compiled once: H's branches, μ of ∂F⁺/∂x and ∂F⁻/∂x, and
/// for each H branch the branches of μ(g(u⁺ − u⁻)∇H_kᵀ) (condition 3 with that branch's
/// gradient).
pub(crate) struct MarginQuantities {
    enc: Enclosure,
    h: std::ops::Range<usize>,
    /// ∇H_k per H branch (n outputs each), and W⁻ᵀ∇H_k (the rank-one test's b).
    h_grad: Vec<std::ops::Range<usize>>,
    h_grad_weighted: Vec<std::ops::Range<usize>>,
    /// The jump g(u⁺ − u⁻) = d·a in the norm's coordinates, as the certificate has it.
    jump_dir: std::ops::Range<usize>,
    jump_scale: Option<usize>,
    kind: NormKind,
    /// μ(∂F±/∂x) as the certificate encloses them (λmax bounds for μ2 with n ≥ 3), and for
    /// μ2 with n ≥ 3 also Gershgorin's bound (the smaller upper bound is taken).
    plus: MeasureForm,
    minus: MeasureForm,
    plus_gershgorin: Option<std::ops::Range<usize>>,
    minus_gershgorin: Option<std::ops::Range<usize>>,
    n: usize,
    jump: Vec<std::ops::Range<usize>>,
    /// Guards: F⁺ (n), then F⁻ (n), judged for jumps as the certificate judges them.
    field_plus: std::ops::Range<usize>,
    field_minus: std::ops::Range<usize>,
}

impl MarginQuantities {
    pub(crate) fn new(sys: &System) -> Result<Self, RobustError> {
        let n = sys.n;
        let sym = sys.symbolic();
        let mut graph = sym.graph.clone();
        let mut outputs = switching_branches(&mut graph, sys)?;
        let h = 0..outputs.len();
        let plus = measure_form(&mut graph, &sys.norm, sym.jac_plus, n, &mut outputs);
        let minus = measure_form(&mut graph, &sys.norm, sym.jac_minus, n, &mut outputs);
        let mut gershgorin = |jac: &[crate::core::expr::NodeId], outputs: &mut Vec<_>| {
            (sys.norm.kind == NormKind::Two && n >= 3).then(|| {
                let (b, _) = mu_branches(&mut graph, &sys.norm, jac, n);
                let r = outputs.len()..outputs.len() + b.len();
                outputs.extend(b);
                r
            })
        };
        let plus_gershgorin = gershgorin(sym.jac_plus, &mut outputs);
        let minus_gershgorin = gershgorin(sym.jac_minus, &mut outputs);
        // g(u⁺ − u⁻), then the rank-one matrix of condition 3 per H branch.
        let jump: Vec<_> = (0..n)
            .map(|r| {
                let mut acc = graph.constant(0.0);
                for k in 0..sym.u_plus.len() {
                    let du = graph.sub(sym.u_plus[k], sym.u_minus[k]);
                    let t = graph.mul(sym.g[r][k], du);
                    acc = graph.add(acc, t);
                }
                acc
            })
            .collect();
        let mut jump_ranges = Vec::new();
        let mut h_grad = Vec::new();
        let mut h_grad_weighted = Vec::new();
        let h_nodes: Vec<_> = outputs[h.clone()].to_vec();
        for e in h_nodes {
            let grad: Vec<_> = (0..n).map(|k| graph.diff(e, k as u32)).collect();
            let m: Vec<_> = (0..n * n)
                .map(|k| graph.mul(jump[k / n], grad[k % n]))
                .collect();
            h_grad.push(outputs.len()..outputs.len() + n);
            outputs.extend(&grad);
            let weighted = weighted_covector(&mut graph, &sys.norm, &grad);
            h_grad_weighted.push(outputs.len()..outputs.len() + n);
            outputs.extend(weighted);
            let (b, _) = mu_branches(&mut graph, &sys.norm, &m, n);
            jump_ranges.push(outputs.len()..outputs.len() + b.len());
            outputs.extend(b);
        }
        let (jump_dir, jump_scale) = jump_outputs(&mut graph, sys, &mut outputs);
        let no = outputs.len();
        let guards: Vec<_> = sym
            .field_plus
            .iter()
            .chain(sym.field_minus)
            .copied()
            .collect();
        Ok(Self {
            enc: Enclosure::with_guards(&mut graph, &outputs, &guards, n + sys.n_params()),
            h,
            h_grad,
            h_grad_weighted,
            jump_dir,
            jump_scale,
            kind: sys.norm.kind,
            n,
            plus_gershgorin,
            minus_gershgorin,
            plus,
            minus,
            jump: jump_ranges,
            field_plus: no..no + n,
            field_minus: no + n..no + 2 * n,
        })
    }

    /// An upper bound of the worst μ the mis-measured switch may meet on a box, on the
    /// certificate's own judgement: +∞ where H may be undefined or jump, where a field that
    /// may act (F⁺ where H ≥ −η, F⁻ where H ≤ η) may be undefined or jump or has an
    /// undefined Jacobian, and where the switching surface may lie (|H| ≤ η) unless one H
    /// branch alone is active there, C¹ with a component of ∇H bounded away from 0 (every
    /// level −e of H a regular value) and condition 3 is proved.
    fn worst_on(&self, bx: &[Interval], eta: f64, e: &mut Enclosed, work: &mut Enclosed) -> f64 {
        self.enc.enclose(bx, e);
        if e.weakest(self.h.clone()) != Decoration::Continuous {
            return f64::INFINITY;
        }
        let hb = &e.values[self.h.clone()];
        let h = max_of(hb);
        let (meets_plus, meets_minus) = (h.hi >= -eta, h.lo <= eta);
        for (meets, field, mu) in [
            (meets_plus, &self.field_plus, &self.plus),
            (meets_minus, &self.field_minus, &self.minus),
        ] {
            if meets
                && (e.weakest(field.clone()) != Decoration::Continuous
                    || e.weakest(mu.range()) == Decoration::Undefined)
            {
                return f64::INFINITY;
            }
        }
        if meets_plus && meets_minus && !self.band_proved(bx, eta, e, work) {
            return f64::INFINITY;
        }
        let mut worst = f64::NEG_INFINITY;
        let mu = |form: &MeasureForm, gershgorin: &Option<std::ops::Range<usize>>| {
            let bound = form.enclose(&e.values, self.n).hi;
            match gershgorin {
                Some(r) => bound.min(max_of(&e.values[r.clone()]).hi),
                None => bound,
            }
        };
        if meets_plus {
            worst = worst.max(mu(&self.plus, &self.plus_gershgorin));
        }
        if meets_minus {
            worst = worst.max(mu(&self.minus, &self.minus_gershgorin));
        }
        if worst.is_nan() { f64::INFINITY } else { worst }
    }

    /// Where the biased switching surface may lie on the box: the one H branch that can be
    /// the max there is C¹ with ∇H ≠ 0, and μ(g(u⁺ − u⁻)∇Hᵀ) ≤ 0 is proved (NaN is not)
    /// on the box narrowed to the band |H| ≤ η, by its enclosure or by the certificate's
    /// exact rank-one test.
    fn band_proved(&self, bx: &[Interval], eta: f64, e: &Enclosed, work: &mut Enclosed) -> bool {
        let hb = &e.values[self.h.clone()];
        let top = hb.iter().map(|v| v.lo).fold(f64::NEG_INFINITY, f64::max);
        let mut active = (0..hb.len()).filter(|&k| hb[k].hi >= top);
        let (Some(k), None) = (active.next(), active.next()) else {
            return false;
        };
        let grad = self.h_grad[k].clone();
        if e.weakest(grad.clone()) != Decoration::Continuous
            || !e.values[grad].iter().any(|g| g.excludes_zero())
        {
            return false;
        }
        // Condition 3 only matters where a biased surface {H = −e} may lie.
        let Some(band) = self.narrow_to_band(bx, k, eta, e, work) else {
            return true;
        };
        self.enc.enclose(&band, work);
        let e = &*work;
        if e.weakest(self.jump[k].clone()) == Decoration::Undefined {
            return false;
        }
        let m3 = max_of(&e.values[self.jump[k].clone()]);
        let scale = self
            .jump_scale
            .map_or(Interval::point(1.0), |s| e.values[s]);
        let jump = self.jump_dir.start..self.jump_dir.end + usize::from(self.jump_scale.is_some());
        m3.hi <= 0.0
            || (e.weakest(jump) != Decoration::Undefined
                && rank_one_nonpositive(
                    self.kind,
                    &e.values[self.jump_dir.clone()],
                    scale,
                    &e.values[self.h_grad_weighted[k].clone()],
                ))
    }

    /// A box holding the band {|H_k| ≤ η} ∩ `bx`, where H = H_k is C¹ with ∂H_k/∂x_i ≠ 0
    /// for some i (checked by the caller): x_i narrowed by interval Newton steps,
    /// x_i ∈ m + ([−η, η] − H_k(m, B))/∂_iH_k(B) (the mean-value theorem along x_i). None
    /// when the band provably misses the box.
    fn narrow_to_band(
        &self,
        bx: &[Interval],
        k: usize,
        eta: f64,
        e: &Enclosed,
        work: &mut Enclosed,
    ) -> Option<Vec<Interval>> {
        let grad = &e.values[self.h_grad[k].clone()];
        narrow_to_level(bx, grad, Interval::new(-eta, eta), |at_m| {
            self.enc.enclose(at_m, work);
            let h = self.h.start + k;
            (work.decorations[h] != Decoration::Undefined).then_some(work.values[h])
        })
    }

    fn rate(&self, sys: &System, eta: f64, max_boxes: usize) -> f64 {
        // C_d × P: the rate holds for every value of the uncertain parameters.
        let root: Vec<Interval> = sys
            .certify_box()
            .iter()
            .map(|[lo, hi]| Interval::new(*lo, *hi))
            .collect();
        self.rate_on(root, eta, max_boxes)
    }

    /// The proved rate on a box of C_d × P (states, then every uncertain parameter): see
    /// [`rate_under_error`].
    pub(crate) fn rate_on(&self, root: Vec<Interval>, eta: f64, max_boxes: usize) -> f64 {
        self.rate_above(root, eta, max_boxes, f64::NEG_INFINITY)
    }

    /// `max(rate_on(root, eta, max_boxes), floor)` for a rate `floor` proved otherwise,
    /// the same number with less work: the search stops once it cannot end above the
    /// floor. Its result exceeds the floor only when every box left has a worst bound
    /// below −floor, and each box at or above it needs a split (two more boxes) of its own.
    pub(crate) fn rate_above(
        &self,
        root: Vec<Interval>,
        eta: f64,
        max_boxes: usize,
        floor: f64,
    ) -> f64 {
        #[derive(PartialEq)]
        struct Item(f64, Vec<Interval>, u32);
        impl Eq for Item {}
        impl PartialOrd for Item {
            fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
                Some(self.cmp(o))
            }
        }
        impl Ord for Item {
            fn cmp(&self, o: &Self) -> std::cmp::Ordering {
                self.0.total_cmp(&o.0)
            }
        }
        let mut e = Enclosed::default();
        let mut work = Enclosed::default();
        let mut heap = std::collections::BinaryHeap::new();
        let blocks = |w: f64| w >= -floor;
        let w = self.worst_on(&root, eta, &mut e, &mut work);
        let mut blocking = usize::from(blocks(w));
        heap.push(Item(w, root, 0));
        let mut evaluated = 1;
        let mut finished = f64::NEG_INFINITY;
        while let Some(Item(w, bx, depth)) = heap.pop() {
            if floor > f64::NEG_INFINITY && evaluated + 2 * blocking > max_boxes {
                return floor;
            }
            blocking -= usize::from(blocks(w));
            if w <= finished {
                // Every box left is no worse than one already at its limit.
                heap.push(Item(w, bx, depth));
                break;
            }
            if evaluated + 2 > max_boxes || depth >= 40 {
                finished = finished.max(w);
                heap.push(Item(w, bx, depth));
                break;
            }
            let k = (0..bx.len())
                .max_by(|&a, &b| bx[a].width().total_cmp(&bx[b].width()))
                .unwrap_or(0);
            let mid = bx[k].mid();
            for half in [Interval::new(bx[k].lo, mid), Interval::new(mid, bx[k].hi)] {
                let mut child = bx.clone();
                child[k] = half;
                let wc = self.worst_on(&child, eta, &mut e, &mut work);
                evaluated += 1;
                blocking += usize::from(blocks(wc));
                heap.push(Item(wc, child, depth + 1));
            }
        }
        // The worst bound among the boxes left (all of C_d is covered by them).
        let top = heap.peek().map_or(f64::NEG_INFINITY, |i| i.0).max(finished);
        (-top).max(floor)
    }
}

/// The branch-and-bound budget of a measurement margin (boxes per η) that the playground,
/// the report and `robust` share, so that they print the same proved rates.
pub const MARGIN_BOXES: usize = 3000;

/// The rate guaranteed under measurement errors of H: a few η and the largest η that keeps
/// a required rate.
#[derive(Debug, Clone, serde::Serialize)]
pub struct MeasurementMargin {
    /// (η, proved rate) pairs, η from 0 up.
    pub table: Vec<(f64, f64)>,
    /// The rate asked for (the certificate's c̄ − δ, or c̄/2).
    pub required_rate: f64,
    /// The largest η found (by bisection) with proved rate ≥ `required_rate`; 0 if even η = 0
    /// does not prove it.
    pub eta_max: f64,
    /// What the η are relative to: max |H| sampled over C_d.
    pub h_scale: f64,
    /// The boxes each η's branch-and-bound had (a larger budget proves rates as high or
    /// higher).
    pub max_boxes: usize,
}

/// Tabulates [`rate_under_error`] and bisects for the largest η keeping `required_rate`.
pub fn measurement_margin(
    sys: &System,
    required_rate: f64,
    max_boxes: usize,
) -> Result<MeasurementMargin, RobustError> {
    if !(required_rate.is_finite()) {
        return Err(RobustError::Eta(required_rate));
    }
    let q = MarginQuantities::new(sys)?;
    // max |H| on a grid of all of C_d (S⁺ and S⁻ alike).
    let region = sys.scenario.region_box();
    let per_axis = (4096f64.powf(1.0 / sys.n as f64).floor() as usize).max(2);
    let mut ev = sys.evaluator();
    let mut h_scale = 0.0f64;
    let mut x = vec![0.0; sys.n];
    for k in 0..per_axis.pow(sys.n as u32) {
        let mut rest = k;
        for (xi, [lo, hi]) in x.iter_mut().zip(&region) {
            *xi = lo + (hi - lo) * (rest % per_axis) as f64 / (per_axis - 1) as f64;
            rest /= per_axis;
        }
        let v = ev.h_value(&x).abs();
        if v.is_finite() {
            h_scale = h_scale.max(v);
        }
    }
    let h_scale = h_scale.max(1e-12);
    let table: Vec<(f64, f64)> = [0.0, 1e-3, 1e-2, 3e-2, 0.1]
        .iter()
        .map(|f| {
            let eta = f * h_scale;
            (eta, q.rate(sys, eta, max_boxes))
        })
        .collect();
    let (mut lo, mut hi) = (0.0, h_scale);
    let eta_max = if q.rate(sys, 0.0, max_boxes) < required_rate {
        0.0
    } else if q.rate(sys, hi, max_boxes) >= required_rate {
        hi
    } else {
        for _ in 0..12 {
            let mid = 0.5 * (lo + hi);
            if q.rate(sys, mid, max_boxes) >= required_rate {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    };
    Ok(MeasurementMargin {
        table,
        required_rate,
        eta_max,
        h_scale,
        max_boxes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::model::shipped::shipped;

    #[test]
    fn example1s_gain_is_the_norm_of_its_constant_column() {
        // g = (1, 2): |g|₁ = 3.
        let sys = System::new(&shipped("example1")).unwrap();
        let g = gain_bound(&sys, 0);
        assert!((3.0..3.0 + 1e-9).contains(&g), "{g}");
    }

    #[test]
    fn the_rate_under_error_degrades_like_its_closed_form() {
        // Example 1: μ1(∂F⁻/∂x) = max(−4, 2x2 − 6) = H − c̄ with H = 2x2 − 4 where 2x2 − 6 ≥ −4;
        // u⁻ acting on {H < η} meets μ up to η − 2, and u⁺ stays at ≤ −2 on all of C_d, so
        // c(η) = 2 − η for η ≤ 2.
        let sys = System::new(&shipped("example1")).unwrap();
        for eta in [0.0, 0.1, 0.5, 1.0] {
            let c = rate_under_error(&sys, eta, 4000).unwrap();
            assert!(
                c <= 2.0 - eta + 1e-12,
                "η = {eta}: {c} claims more than the truth"
            );
            assert!(c >= 2.0 - eta - 0.05, "η = {eta}: {c} is needlessly loose");
        }
    }

    #[test]
    fn no_rate_is_claimed_where_a_biased_switch_breaks_condition_3() {
        // f = (−x1, −3x2), u± = ±x2 on x2's channel, H = x2, μ∞: condition 3 holds on Σ
        // itself (μ(g(u⁺−u⁻)∇Hᵀ) = max(0, 2x2) = 0 at x2 = 0) but fails for x2 > 0, so a
        // bias e > 0 moves the switch to where pairs separate: no rate may be claimed.
        let sc = Scenario::from_toml(
            r#"
states = ["x1", "x2"]
f = ["-x1", "-3*x2"]
g = [["0"], ["1"]]
u_plus = ["x2"]
u_minus = ["-x2"]
switching = "x2"
[measure]
norm = "inf"
c_bar = 0.5
[region]
x1 = [-1.0, 1.0]
x2 = [-1.0, 1.0]
"#,
        )
        .unwrap();
        let sys = System::new(&sc).unwrap();
        let r = rate_under_error(&sys, 0.1, 4000).unwrap();
        assert!(r <= 0.0, "a rate {r} was claimed");
        assert!(rate_under_error(&sys, f64::NAN, 10).is_err());
        assert!(rate_under_error(&sys, -1.0, 10).is_err());
    }

    #[test]
    fn the_disturbance_is_bounded_by_its_bound() {
        let mut sc = shipped("example1");
        sc.disturbance = Some(DisturbanceSpec {
            input: "u".into(),
            bound: 0.7,
            signal: "random".into(),
            seed: 3,
        });
        let d = Disturbance::of(&sc).unwrap().unwrap();
        let dis = disturbed(&sc, &d);
        let nominal = System::new(&sc).unwrap();
        let sys = System::new(&dis).unwrap();
        let (mut a, mut b) = (nominal.evaluator(), sys.evaluator());
        let (mut u0, mut u1) = ([0.0], [0.0]);
        for k in 0..200 {
            let x = [-10.0 + 0.1 * k as f64, 7.0 - 0.08 * k as f64];
            a.input(crate::core::model::system::Field::Plus, &x, &mut u0);
            b.input(crate::core::model::system::Field::Plus, &x, &mut u1);
            assert!((u1[0] - u0[0]).abs() <= 0.7 + 1e-12);
            assert_eq!(a.h_value(&x), b.h_value(&x), "H is the nominal one");
        }
    }
}
