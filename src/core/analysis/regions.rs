//! Where H changes sign: the S⁺/S⁻ classification of a point, area fractions, Σ as
//! polylines (marching squares) and Σ points on segments (bisection).

use super::grid::Grid;
use serde::Serialize;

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

/// The point of Σ on the segment from x (where H = hx) to y, when H changes sign strictly
/// between them (exact zeros at the ends are the caller's: they are Σ points themselves).
pub fn sigma_on_edge(
    ev: &mut crate::core::model::system::Evaluator<'_>,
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
    ev: &mut crate::core::model::system::Evaluator<'_>,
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
