//! μ maps over a 2-D window, the S⁺/S⁻/Σ classification, Σ as polylines, and the check of
//! the three conditions of Theorem 3 over the desired set C_d.

use rayon::prelude::*;
use serde::Serialize;

use super::expr::BATCH;
use super::measure::{NormKind, mu_plain};
use super::system::{Field, Loop, System};

/// A 2-D slice of state space: two plotted states, the rest fixed.
#[derive(Debug, Clone, PartialEq)]
pub struct Slice {
    /// State index on the horizontal axis.
    pub ax: usize,
    /// State index on the vertical axis.
    pub ay: usize,
    /// A full state vector; entries `ax` and `ay` are overwritten per point.
    pub base: Vec<f64>,
    /// Horizontal range.
    pub x: [f64; 2],
    /// Vertical range.
    pub y: [f64; 2],
}

impl Slice {
    /// The scenario's default view: its `[view]` axes over its `[region]` box.
    pub fn from_system(sys: &System) -> Self {
        let sc = &sys.scenario;
        let (ax, ay) = sc.view_axes();
        let base = (0..sys.n).map(|i| sc.fixed_value(i)).collect();
        Self {
            ax,
            ay,
            base,
            x: sc.range(ax),
            y: sc.range(ay.min(sys.n - 1)),
        }
    }

    /// The state at grid point (ix, iy) of an nx×ny grid.
    pub fn state_at(&self, ix: usize, iy: usize, nx: usize, ny: usize) -> Vec<f64> {
        let mut s = self.base.clone();
        s[self.ax] = lerp(self.x, ix, nx);
        if self.ay != self.ax {
            s[self.ay] = lerp(self.y, iy, ny);
        }
        s
    }
}

/// `lo + i (hi − lo)/(n − 1)`, the grid convention of the `map` command.
#[inline]
pub fn lerp(r: [f64; 2], i: usize, n: usize) -> f64 {
    if n <= 1 {
        return 0.5 * (r[0] + r[1]);
    }
    r[0] + i as f64 * (r[1] - r[0]) / (n - 1) as f64
}

/// A scalar field sampled on a grid, `values[iy * nx + ix]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// Columns.
    pub nx: usize,
    /// Rows.
    pub ny: usize,
    /// Row-major values, y outer.
    pub values: Vec<f64>,
    /// The slice it was computed on.
    pub slice: Slice,
}

impl Grid {
    /// Minimum and maximum over the finite values (None if none is finite).
    pub fn finite_range(&self) -> Option<(f64, f64)> {
        let mut it = self.values.iter().copied().filter(|v| v.is_finite());
        let first = it.next()?;
        Some(it.fold((first, first), |(lo, hi), v| (lo.min(v), hi.max(v))))
    }
}

/// μ of the Jacobian of a loop over the slice, on an nx×ny grid, using all cores.
pub fn mu_map(sys: &System, l: Loop, slice: &Slice, nx: usize, ny: usize) -> Grid {
    let mut values = vec![0.0; nx * ny];
    values.par_chunks_mut(nx.max(1)).enumerate().for_each_init(
        || sys.jacobian_program(l).scratch(),
        |scratch, (iy, row)| mu_row(sys, l, slice, nx, ny, iy, scratch, row),
    );
    Grid {
        nx,
        ny,
        values,
        slice: slice.clone(),
    }
}

/// Computes one row of [`mu_map`] (exposed so that wasm can spread rows over frames).
#[allow(clippy::too_many_arguments)]
pub fn mu_row(
    sys: &System,
    l: Loop,
    slice: &Slice,
    nx: usize,
    ny: usize,
    iy: usize,
    scratch: &mut super::expr::Scratch,
    row: &mut [f64],
) {
    let prog = sys.jacobian_program(l);
    let n = sys.n;
    for (k, &b) in slice.base.iter().enumerate() {
        prog.fill_input(scratch, k, b);
    }
    if slice.ay != slice.ax {
        prog.fill_input(scratch, slice.ay, lerp(slice.y, iy, ny));
    }
    let mut xs = [0.0f64; BATCH];
    let mut start = 0;
    let plain2 = n == 2 && !sys.norm.is_weighted();
    let mut a = vec![0.0; n * n];
    while start < nx {
        let len = (nx - start).min(BATCH);
        for (i, x) in xs.iter_mut().enumerate().take(len) {
            *x = lerp(slice.x, start + i, nx);
        }
        prog.set_input(scratch, slice.ax, &xs[..len]);
        prog.run_batch(scratch, len);
        let out = &mut row[start..start + len];
        if plain2 {
            let (j11, j12, j21, j22) = (
                prog.output(scratch, 0),
                prog.output(scratch, 1),
                prog.output(scratch, 2),
                prog.output(scratch, 3),
            );
            match sys.norm.kind {
                NormKind::One => {
                    for i in 0..len {
                        out[i] = max_nan(j11[i] + j21[i].abs(), j22[i] + j12[i].abs());
                    }
                }
                NormKind::Inf => {
                    for i in 0..len {
                        out[i] = max_nan(j11[i] + j12[i].abs(), j22[i] + j21[i].abs());
                    }
                }
                NormKind::Two => {
                    for i in 0..len {
                        let m = 0.5 * (j11[i] + j22[i]);
                        let d = 0.5 * (j11[i] - j22[i]);
                        let o = 0.5 * (j12[i] + j21[i]);
                        out[i] = m + (d * d + o * o).sqrt();
                    }
                }
            }
        } else {
            for (i, o) in out.iter_mut().enumerate() {
                for (e, ae) in a.iter_mut().enumerate() {
                    *ae = prog.output(scratch, e)[i];
                }
                *o = if sys.norm.is_weighted() {
                    sys.norm.mu(&a, n)
                } else {
                    mu_plain(sys.norm.kind, &a, n)
                };
            }
        }
        start += len;
    }
}

#[inline]
fn max_nan(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// Region of a point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Region {
    /// H > 0: control on.
    #[serde(rename = "S+")]
    SPlus,
    /// H < 0: control off.
    #[serde(rename = "S-")]
    SMinus,
    /// H = 0 (within tolerance).
    #[serde(rename = "Sigma")]
    Sigma,
    /// H is NaN or infinite.
    #[serde(rename = "undefined")]
    Undefined,
}

impl Region {
    /// "S+", "S-", "Sigma" or "undefined".
    pub fn label(self) -> &'static str {
        match self {
            Region::SPlus => "S+",
            Region::SMinus => "S-",
            Region::Sigma => "Sigma",
            Region::Undefined => "undefined",
        }
    }
}

/// Classifies a value of H (with a relative tolerance for Σ).
pub fn classify(h: f64, scale: f64) -> Region {
    if !h.is_finite() {
        Region::Undefined
    } else if h.abs() <= 1e-12 * scale.max(1.0) {
        Region::Sigma
    } else if h > 0.0 {
        Region::SPlus
    } else {
        Region::SMinus
    }
}

/// Area fractions of a map of H over a window.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Fractions {
    /// Fraction of points in S⁺.
    pub s_plus: f64,
    /// Fraction in S⁻.
    pub s_minus: f64,
    /// Fraction undefined (NaN/inf).
    pub undefined: f64,
}

/// Fractions of S⁺/S⁻/undefined for an H grid.
pub fn fractions(h: &Grid) -> Fractions {
    let total = h.values.len().max(1) as f64;
    let (mut p, mut m, mut u) = (0usize, 0usize, 0usize);
    for &v in &h.values {
        if !v.is_finite() {
            u += 1;
        } else if v > 0.0 {
            p += 1;
        } else if v < 0.0 {
            m += 1;
        }
    }
    Fractions {
        s_plus: p as f64 / total,
        s_minus: m as f64 / total,
        undefined: u as f64 / total,
    }
}

/// Σ as polylines in the slice's (x, y) coordinates, by marching squares with linear
/// interpolation on an H grid.
pub fn sigma_polylines(h: &Grid) -> Vec<Vec<[f64; 2]>> {
    let (nx, ny) = (h.nx, h.ny);
    if nx < 2 || ny < 2 {
        return Vec::new();
    }
    let v = |ix: usize, iy: usize| h.values[iy * nx + ix];
    let px = |ix: f64| h.slice.x[0] + ix * (h.slice.x[1] - h.slice.x[0]) / (nx - 1) as f64;
    let py = |iy: f64| h.slice.y[0] + iy * (h.slice.y[1] - h.slice.y[0]) / (ny - 1) as f64;
    // Edge crossing points keyed by edge id, so that segments can be chained.
    let mut segments: Vec<(u64, u64)> = Vec::new();
    let mut points: std::collections::HashMap<u64, [f64; 2]> = std::collections::HashMap::new();
    let hkey = |ix: usize, iy: usize| ((iy * nx + ix) as u64) << 1;
    let vkey = |ix: usize, iy: usize| (((iy * nx + ix) as u64) << 1) | 1;
    let mut edge = |key: u64, a: f64, b: f64, p0: [f64; 2], p1: [f64; 2]| -> Option<u64> {
        if !(a.is_finite() && b.is_finite()) || (a > 0.0) == (b > 0.0) {
            return None;
        }
        let t = if a == b { 0.5 } else { a / (a - b) };
        points
            .entry(key)
            .or_insert([p0[0] + t * (p1[0] - p0[0]), p0[1] + t * (p1[1] - p0[1])]);
        Some(key)
    };
    for iy in 0..ny - 1 {
        for ix in 0..nx - 1 {
            let (a, b, c, d) = (v(ix, iy), v(ix + 1, iy), v(ix + 1, iy + 1), v(ix, iy + 1));
            let (x0, x1, y0, y1) = (
                px(ix as f64),
                px(ix as f64 + 1.0),
                py(iy as f64),
                py(iy as f64 + 1.0),
            );
            let mut hits = Vec::with_capacity(4);
            if let Some(k) = edge(hkey(ix, iy), a, b, [x0, y0], [x1, y0]) {
                hits.push(k);
            }
            if let Some(k) = edge(vkey(ix + 1, iy), b, c, [x1, y0], [x1, y1]) {
                hits.push(k);
            }
            if let Some(k) = edge(hkey(ix, iy + 1), d, c, [x0, y1], [x1, y1]) {
                hits.push(k);
            }
            if let Some(k) = edge(vkey(ix, iy), a, d, [x0, y0], [x0, y1]) {
                hits.push(k);
            }
            match hits.len() {
                2 => segments.push((hits[0], hits[1])),
                4 => {
                    // Saddle: decide by the centre value.
                    let centre = 0.25 * (a + b + c + d);
                    if (centre > 0.0) == (a > 0.0) {
                        segments.push((hits[0], hits[1]));
                        segments.push((hits[2], hits[3]));
                    } else {
                        segments.push((hits[0], hits[3]));
                        segments.push((hits[1], hits[2]));
                    }
                }
                _ => {}
            }
        }
    }
    chain(segments, &points)
}

fn chain(
    segments: Vec<(u64, u64)>,
    points: &std::collections::HashMap<u64, [f64; 2]>,
) -> Vec<Vec<[f64; 2]>> {
    use std::collections::HashMap;
    let mut adj: HashMap<u64, Vec<usize>> = HashMap::new();
    for (i, &(a, b)) in segments.iter().enumerate() {
        adj.entry(a).or_default().push(i);
        adj.entry(b).or_default().push(i);
    }
    let mut used = vec![false; segments.len()];
    let mut lines = Vec::new();
    // Start from open ends first, then close loops.
    let mut order: Vec<usize> = (0..segments.len()).collect();
    order.sort_by_key(|&i| {
        let (a, b) = segments[i];
        let open = adj[&a].len() == 1 || adj[&b].len() == 1;
        if open { 0 } else { 1 }
    });
    for &s in &order {
        if used[s] {
            continue;
        }
        used[s] = true;
        let (a, b) = segments[s];
        let (start, mut cur) = if adj[&b].len() == 1 { (b, a) } else { (a, b) };
        let mut keys = vec![start, cur];
        loop {
            let next = adj[&cur].iter().copied().find(|&i| !used[i]);
            let Some(i) = next else { break };
            used[i] = true;
            let (p, q) = segments[i];
            cur = if p == cur { q } else { p };
            keys.push(cur);
        }
        lines.push(keys.iter().map(|k| points[k]).collect());
    }
    lines
}

/// One condition's outcome.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConditionResult {
    /// 1, 2 or 3.
    pub id: u8,
    /// Whether it holds at every checked point.
    pub holds: bool,
    /// The worst value (largest μ for 1 and 2, largest |μ| for 3); None if no point was checked.
    pub worst: Option<f64>,
    /// Where the worst value is attained.
    pub at: Option<Vec<f64>>,
    /// How many points were checked.
    pub points: usize,
    /// Points where the value is NaN/inf (division by zero etc.).
    pub undefined: usize,
    /// The first undefined point.
    pub undefined_at: Option<Vec<f64>>,
    /// The limit the worst value is compared against (−c̄ for 1 and 2, 0 for 3).
    pub limit: f64,
}

/// The three conditions of Theorem 3 over C_d.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConditionsReport {
    /// All three hold.
    pub holds: bool,
    /// c = min(c1, c2) with c_i = −max μ over the set (None when both sets are empty).
    pub rate: Option<f64>,
    /// Conditions 1, 2, 3.
    pub conditions: Vec<ConditionResult>,
    /// Norm used.
    pub norm: String,
    /// The desired rate c̄.
    pub c_bar: f64,
    /// Grid points per axis.
    pub grid: usize,
    /// Number of Σ points located.
    pub sigma_points: usize,
    /// Σ points where the automatic H has two active branches (or a |·| kink).
    pub ambiguous_branch_points: usize,
    /// Σ points where ∇H vanishes (|∇H|·diam C_d ≤ 1e-8·max|H|): 0 is not a regular value
    /// of H there, the theorem does not apply, and the check fails.
    pub singular_sigma_points: usize,
    /// The first such point.
    pub singular_at: Option<Vec<f64>>,
    /// Where f, g, u± or H may jump in C_d: the theorem needs them C¹, the check fails.
    pub discontinuities: Vec<super::system::Discontinuity>,
}

struct Acc {
    worst: f64,
    at: Option<Vec<f64>>,
    points: usize,
    undefined: usize,
    undefined_at: Option<Vec<f64>>,
}

impl Acc {
    fn new() -> Self {
        Self {
            worst: f64::NEG_INFINITY,
            at: None,
            points: 0,
            undefined: 0,
            undefined_at: None,
        }
    }
    fn push(&mut self, v: f64, x: &[f64]) {
        self.points += 1;
        if !v.is_finite() {
            self.undefined += 1;
            if self.undefined_at.is_none() {
                self.undefined_at = Some(x.to_vec());
            }
        } else if v > self.worst {
            self.worst = v;
            self.at = Some(x.to_vec());
        }
    }
    fn merge(mut self, o: Acc) -> Acc {
        self.points += o.points;
        self.undefined += o.undefined;
        if self.undefined_at.is_none() {
            self.undefined_at = o.undefined_at;
        }
        if o.worst > self.worst {
            self.worst = o.worst;
            self.at = o.at;
        }
        self
    }
    /// The condition's result: it holds when every point was defined and `within` accepts
    /// the worst value.
    fn result(self, id: u8, limit: f64, within: impl FnOnce(f64) -> bool) -> ConditionResult {
        let worst = self.at.as_ref().map(|_| self.worst);
        let ok_value = worst.is_none_or(within);
        ConditionResult {
            id,
            holds: ok_value && self.undefined == 0,
            worst,
            at: self.at,
            points: self.points,
            undefined: self.undefined,
            undefined_at: self.undefined_at,
            limit,
        }
    }
}

/// The axes of the C_d grid: states with a `[region]` range are sampled, the others fixed.
fn grid_axes(sys: &System, grid: usize) -> Vec<Vec<f64>> {
    let sc = &sys.scenario;
    let (ax, ay) = sc.view_axes();
    let sampled: Vec<usize> = (0..sys.n)
        .filter(|&i| sc.has_range(i) || i == ax || i == ay)
        .collect();
    let d = sampled.len().max(1);
    let max_total = 4.0e6f64;
    let per = grid
        .min(max_total.powf(1.0 / d as f64).floor() as usize)
        .max(2);
    (0..sys.n)
        .map(|i| {
            if sampled.contains(&i) {
                let r = sc.range(i);
                (0..per).map(|k| lerp(r, k, per)).collect()
            } else {
                vec![sc.fixed_value(i)]
            }
        })
        .collect()
}

/// Checks the three conditions of Theorem 3 on a grid over C_d (states without a range are
/// held at their `[view] fixed` value) and at Σ points found by bisection on grid edges.
pub fn check_conditions(sys: &System, grid: usize) -> ConditionsReport {
    let n = sys.n;
    let axes = grid_axes(sys, grid);
    let dims: Vec<usize> = axes.iter().map(Vec::len).collect();
    let total: usize = dims.iter().product();
    let c_bar = sys.c_bar;
    let tol = 1e-9 * c_bar.abs().max(1.0);
    let index_to_state = |mut idx: usize| -> (Vec<f64>, Vec<usize>) {
        let mut x = vec![0.0; n];
        let mut ix = vec![0; n];
        for i in 0..n {
            ix[i] = idx % dims[i];
            idx /= dims[i];
            x[i] = axes[i][ix[i]];
        }
        (x, ix)
    };
    // Pass 1: grid points. Also collect Σ crossings along each axis edge.
    let chunk = 4096;
    let nchunks = total.div_ceil(chunk);
    let results: Vec<(Acc, Acc, Vec<Vec<f64>>, f64)> = (0..nchunks)
        .into_par_iter()
        .map(|c| {
            let mut ev = sys.evaluator();
            let mut a1 = Acc::new();
            let mut a2 = Acc::new();
            let mut sigma = Vec::new();
            let mut h_max = 0.0f64;
            let mut j = vec![0.0; n * n];
            for idx in c * chunk..((c + 1) * chunk).min(total) {
                let (x, ix) = index_to_state(idx);
                let h = ev.h_value(&x);
                if h.is_finite() {
                    h_max = h_max.max(h.abs());
                }
                let scale = 1.0;
                let region = classify(h, scale);
                if matches!(region, Region::SPlus | Region::Sigma | Region::Undefined) {
                    ev.jacobian(Loop::Plus, &x, &mut j);
                    let v = if region == Region::Undefined {
                        f64::NAN
                    } else {
                        sys.norm.mu(&j, n)
                    };
                    a1.push(v, &x);
                }
                if matches!(region, Region::SMinus | Region::Sigma | Region::Undefined) {
                    ev.jacobian(Loop::Minus, &x, &mut j);
                    let v = if region == Region::Undefined {
                        f64::NAN
                    } else {
                        sys.norm.mu(&j, n)
                    };
                    a2.push(v, &x);
                }
                if region == Region::Sigma {
                    sigma.push(x.clone());
                }
                if !h.is_finite() {
                    continue;
                }
                // Edges to the next point along each sampled axis.
                for i in 0..n {
                    if ix[i] + 1 >= dims[i] {
                        continue;
                    }
                    let mut y = x.clone();
                    y[i] = axes[i][ix[i] + 1];
                    if let Some(p) = sigma_on_edge(&mut ev, &x, &y, h) {
                        sigma.push(p);
                    }
                }
            }
            (a1, a2, sigma, h_max)
        })
        .collect();
    let mut a1 = Acc::new();
    let mut a2 = Acc::new();
    let mut sigma = Vec::new();
    let mut h_max = 0.0f64;
    for (x1, x2, s, hm) in results {
        a1 = a1.merge(x1);
        a2 = a2.merge(x2);
        sigma.extend(s);
        h_max = h_max.max(hm);
    }
    let diameter = axes
        .iter()
        .map(|a| (a[a.len() - 1] - a[0]).powi(2))
        .sum::<f64>()
        .sqrt()
        .max(f64::MIN_POSITIVE);
    let singular_grad = 1e-8 * h_max.max(1.0) / diameter;
    // Pass 2: Σ points count for both closures, and condition 3.
    let sigma_results: Vec<SigmaAcc> = sigma
        .par_chunks(256)
        .map(|pts| {
            let mut ev = sys.evaluator();
            let (mut b1, mut b2, mut b3) = (Acc::new(), Acc::new(), Acc::new());
            let mut ambiguous = 0;
            let mut worst_rel = 0.0f64;
            let mut singular: (usize, Option<Vec<f64>>) = (0, None);
            let mut j = vec![0.0; n * n];
            let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
            let mut u = vec![0.0; sys.m];
            let mut grad = vec![0.0; n];
            let mut outer = vec![0.0; n * n];
            for x in pts {
                ev.jacobian(Loop::Plus, x, &mut j);
                b1.push(sys.norm.mu(&j, n), x);
                ev.jacobian(Loop::Minus, x, &mut j);
                b2.push(sys.norm.mu(&j, n), x);
                ev.field(Field::Plus, x, &mut fp, &mut u);
                ev.field(Field::Minus, x, &mut fm, &mut u);
                if ev.grad_h(x, &mut grad) {
                    ambiguous += 1;
                }
                let grad_norm = grad.iter().map(|v| v * v).sum::<f64>().sqrt();
                if grad_norm <= singular_grad {
                    singular.0 += 1;
                    singular.1.get_or_insert_with(|| x.clone());
                }
                for r in 0..n {
                    for c in 0..n {
                        outer[r * n + c] = (fp[r] - fm[r]) * grad[c];
                    }
                }
                let mu3 = sys.norm.mu(&outer, n);
                let scale = sys.norm.induced_norm(&outer, n).max(1e-300);
                // The value reported is |μ| itself; the test is relative to the size of the
                // jump matrix, so that it is scale-free.
                if mu3.is_finite() {
                    b3.push(mu3.abs(), x);
                    worst_rel = worst_rel.max(mu3.abs() / scale.max(1.0));
                } else {
                    b3.push(f64::NAN, x);
                }
            }
            SigmaAcc {
                plus: b1,
                minus: b2,
                cond3: b3,
                worst_rel,
                ambiguous,
                singular,
            }
        })
        .collect();
    let mut a3 = Acc::new();
    let mut ambiguous = 0;
    let mut worst_rel = 0.0f64;
    let (mut singular_sigma_points, mut singular_at) = (0, None);
    for r in sigma_results {
        a1 = a1.merge(r.plus);
        a2 = a2.merge(r.minus);
        a3 = a3.merge(r.cond3);
        ambiguous += r.ambiguous;
        worst_rel = worst_rel.max(r.worst_rel);
        singular_sigma_points += r.singular.0;
        singular_at = singular_at.or(r.singular.1);
    }
    let c1 = a1.at.as_ref().map(|_| -a1.worst);
    let c2 = a2.at.as_ref().map(|_| -a2.worst);
    let rate = match (c1, c2) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (Some(a), None) | (None, Some(a)) => Some(a),
        (None, None) => None,
    };
    let sigma_points = a3.points;
    let r1 = a1.result(1, -c_bar, |w| w <= -c_bar + tol);
    let r2 = a2.result(2, -c_bar, |w| w <= -c_bar + tol);
    // Condition 3 is judged relative to the jump's size (worst_rel), |μ| itself is reported.
    let r3 = a3.result(3, 0.0, |_| worst_rel <= 1e-9);
    let discontinuities = sys.discontinuities().to_vec();
    ConditionsReport {
        holds: r1.holds
            && r2.holds
            && r3.holds
            && singular_sigma_points == 0
            && discontinuities.is_empty(),
        rate,
        conditions: vec![r1, r2, r3],
        norm: sys.norm.kind.as_str().to_string(),
        c_bar,
        grid: dims.iter().copied().max().unwrap_or(0),
        sigma_points,
        ambiguous_branch_points: ambiguous,
        singular_sigma_points,
        singular_at,
        discontinuities,
    }
}

/// What one chunk of Σ points contributes to the conditions.
struct SigmaAcc {
    plus: Acc,
    minus: Acc,
    cond3: Acc,
    /// Largest |μ3| relative to the jump matrix's size.
    worst_rel: f64,
    ambiguous: usize,
    singular: (usize, Option<Vec<f64>>),
}

/// The point of Σ on the segment from x (where H = hx) to y, when H changes sign strictly
/// between them (exact zeros at the ends are the caller's: they are Σ points themselves).
pub fn sigma_on_edge(
    ev: &mut super::system::Evaluator<'_>,
    x: &[f64],
    y: &[f64],
    hx: f64,
) -> Option<Vec<f64>> {
    let hy = ev.h_value(y);
    if hx.is_finite() && hy.is_finite() && hx != 0.0 && hy != 0.0 && (hx > 0.0) != (hy > 0.0) {
        bisect_sigma(ev, x, y, hx, hy)
    } else {
        None
    }
}

/// Finds a point on Σ between x (H = hx) and y (H = hy) of opposite signs.
pub fn bisect_sigma(
    ev: &mut super::system::Evaluator<'_>,
    x: &[f64],
    y: &[f64],
    hx: f64,
    hy: f64,
) -> Option<Vec<f64>> {
    let (mut a, mut b) = (0.0f64, 1.0f64);
    let (mut fa, mut fb) = (hx, hy);
    let mut p = x.to_vec();
    let point = |t: f64, p: &mut Vec<f64>| {
        for i in 0..x.len() {
            p[i] = x[i] + t * (y[i] - x[i]);
        }
    };
    for _ in 0..80 {
        // Illinois-style regula falsi with a bisection fallback.
        let mut t = if fa != fb {
            a - fa * (b - a) / (fb - fa)
        } else {
            0.5 * (a + b)
        };
        if !(t > a && t < b) {
            t = 0.5 * (a + b);
        }
        point(t, &mut p);
        let ft = ev.h_value(&p);
        if !ft.is_finite() {
            return None;
        }
        if ft == 0.0 || (b - a) < 1e-15 {
            return Some(p);
        }
        if (ft > 0.0) == (fa > 0.0) {
            a = t;
            fa = ft;
            fb *= 0.5;
        } else {
            b = t;
            fb = ft;
            fa *= 0.5;
        }
    }
    Some(p)
}

/// What `measure` reports at one point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PointReport {
    /// The point.
    pub point: Vec<f64>,
    /// "1", "2" or "inf".
    pub norm: String,
    /// μ(∂f/∂x).
    pub mu_open_loop: f64,
    /// μ(∂F⁺/∂x).
    pub mu_plus: f64,
    /// μ(∂F⁻/∂x).
    pub mu_minus: f64,
    /// H(x).
    #[serde(rename = "H")]
    pub h: f64,
    /// S+, S- or Sigma.
    pub region: Region,
    /// Active branch of the measure in H (column for μ1, row for μ∞), when H is automatic.
    pub branch: Option<usize>,
    /// Whether two branches tie there.
    pub branch_ambiguous: bool,
    /// ∂f/∂x.
    pub jacobian_open_loop: Vec<Vec<f64>>,
    /// ∂F⁺/∂x.
    pub jacobian_plus: Vec<Vec<f64>>,
    /// ∂F⁻/∂x.
    pub jacobian_minus: Vec<Vec<f64>>,
}

/// Evaluates everything `measure` prints at one point.
pub fn measure_at(sys: &System, x: &[f64]) -> PointReport {
    let n = sys.n;
    let mut ev = sys.evaluator();
    let mut mats = Vec::new();
    let mut mus = Vec::new();
    for l in [Loop::Open, Loop::Plus, Loop::Minus] {
        let mut j = vec![0.0; n * n];
        ev.jacobian(l, x, &mut j);
        mus.push(sys.norm.mu(&j, n));
        mats.push(j.chunks(n).map(<[f64]>::to_vec).collect::<Vec<_>>());
    }
    let hv = ev.h(x);
    PointReport {
        point: x.to_vec(),
        norm: sys.norm.kind.as_str().to_string(),
        mu_open_loop: mus[0],
        mu_plus: mus[1],
        mu_minus: mus[2],
        h: hv.h,
        region: classify(hv.h, 1.0),
        branch: hv.branch.map(|b| b.index),
        branch_ambiguous: hv.branch.is_some_and(|b| b.ambiguous),
        jacobian_open_loop: mats[0].clone(),
        jacobian_plus: mats[1].clone(),
        jacobian_minus: mats[2].clone(),
    }
}

/// H over the slice (μ of the open loop plus c̄ when automatic, the typed H otherwise).
pub fn h_map(sys: &System, slice: &Slice, nx: usize, ny: usize) -> Grid {
    if sys.auto_switching() {
        let mut g = mu_map(sys, Loop::Open, slice, nx, ny);
        for v in &mut g.values {
            *v += sys.c_bar;
        }
        return g;
    }
    let mut values = vec![0.0; nx * ny];
    values
        .par_chunks_mut(nx.max(1))
        .enumerate()
        .for_each(|(iy, row)| {
            let mut ev = sys.evaluator();
            for (ix, v) in row.iter_mut().enumerate() {
                *v = ev.h_value(&slice.state_at(ix, iy, nx, ny));
            }
        });
    Grid {
        nx,
        ny,
        values,
        slice: slice.clone(),
    }
}

/// Points of a grid of C_d sorted by region: S̄⁺ (H ≥ 0), S̄⁻ (H ≤ 0), and Σ with ∇H there
/// (grid points with H = 0 and the crossings of grid edges, found by bisection).
#[derive(Debug, Clone, Default)]
pub struct RegionSamples {
    /// Points with H ≥ 0 (to 1e-12).
    pub plus: Vec<Vec<f64>>,
    /// Points with H ≤ 0 (to 1e-12).
    pub minus: Vec<Vec<f64>>,
    /// Points of Σ and ∇H at each.
    pub sigma: Vec<(Vec<f64>, Vec<f64>)>,
}

/// Samples C_d on `per_axis` points per sampled axis, fewer when that would exceed
/// `max_points` in all.
pub fn sample_regions(sys: &System, per_axis: usize, max_points: f64) -> RegionSamples {
    let n = sys.n;
    let region = sys.scenario.region_box();
    let sampled: Vec<usize> = (0..n).filter(|&i| region[i][1] > region[i][0]).collect();
    let d = sampled.len().max(1);
    let per = per_axis
        .min(max_points.powf(1.0 / d as f64).floor() as usize)
        .max(2);
    let dims: Vec<usize> = (0..n)
        .map(|i| if sampled.contains(&i) { per } else { 1 })
        .collect();
    let total: usize = dims.iter().product();
    let at = |ix: &[usize]| -> Vec<f64> {
        (0..n)
            .map(|i| {
                if dims[i] == 1 {
                    region[i][0]
                } else {
                    lerp(region[i], ix[i], dims[i])
                }
            })
            .collect()
    };
    let mut ev = sys.evaluator();
    let tol = 1e-12;
    let mut plus = Vec::new();
    let mut minus = Vec::new();
    let mut sigma = Vec::new();
    let mut grad = vec![0.0; n];
    for idx in 0..total {
        let mut rest = idx;
        let ix: Vec<usize> = dims
            .iter()
            .map(|&d| {
                let v = rest % d;
                rest /= d;
                v
            })
            .collect();
        let x = at(&ix);
        let h = ev.h_value(&x);
        if !h.is_finite() {
            continue;
        }
        if h >= -tol {
            plus.push(x.clone());
        }
        if h <= tol {
            minus.push(x.clone());
        }
        if h.abs() <= tol {
            // A grid point on Σ itself (the edge search below skips exact zeros).
            ev.grad_h(&x, &mut grad);
            if grad.iter().all(|v| v.is_finite()) {
                sigma.push((x.clone(), grad.clone()));
            }
        }
        for i in 0..n {
            if ix[i] + 1 >= dims[i] {
                continue;
            }
            let mut jx = ix.clone();
            jx[i] += 1;
            let y = at(&jx);
            if let Some(s) = sigma_on_edge(&mut ev, &x, &y, h) {
                ev.grad_h(&s, &mut grad);
                if grad.iter().all(|v| v.is_finite()) {
                    sigma.push((s, grad.clone()));
                }
            }
        }
    }
    RegionSamples { plus, minus, sigma }
}
