//! The heatmap as a fragment shader, generated for one system and one slice's axes: at each
//! pixel of an nx×ny target, μ of ∂f/∂x, ∂F⁺/∂x and ∂F⁻/∂x (the system's own symbolic
//! Jacobians, through [`crate::core::expr::wgsl`]), H, and the colour of the shown value
//! μ + c̄ (the open or the closed loop) in the heatmap's diverging map. The host
//! (`render::gpu_map`) draws it; the CPU map ([`super::mu_map`]) stays the reference.
//!
//! A fragment shader with one uniform buffer, not a compute shader with storage buffers, so
//! that the same text runs on every backend wgpu has, WebGL2 included (which has neither
//! compute shaders nor storage buffers nor storage textures).
//!
//! Everything is f32. μ1 and μ∞ are the column and row sums for any n; μ2 has its closed
//! forms for n ≤ 3 (the 3×3 one trigonometric) and cyclic Jacobi rotations of the symmetric
//! part beyond (at most [`JACOBI_SWEEPS`] sweeps, each quadratically convergent); a weight W enters
//! as W A W⁻¹ with W's entries as constants. Against the f64 map, a point's μ agrees within
//! [`GPU_TOLERANCE`] × (1 + the largest absolute row sum of the weighted Jacobians there):
//! f32 rounding (of the grid's coordinates too: x0 + i·dx in f32), WGSL's accuracy for its
//! built-ins (sin and cos to 2⁻¹¹ absolute on [−π, π]) and acos near a double eigenvalue
//! (√ε_f32 ≈ 3.5·10⁻⁴) all fit inside it. Points where the f64 value is not finite may
//! differ (WGSL lets implementations assume no NaN).
//!
//! Binding (group 0, 0): the uniform buffer [`map_uniforms`] writes: the grid's size, c̄, the
//! colour scale, the loop shown, the grid's `x0, dx, y0, dy`, then the f32 values `[the
//! expressions' constants | base (n)]`, four to a `vec4` (the constants are values, not
//! text, so a parameter's new value needs no new pipeline). Targets: 0, the colour
//! (`rgba8unorm` holding the sRGB bytes, as egui's textures), its first row the top of the
//! window (the largest y); 1, with [`Outputs::Maps`],
//! the f32 bits of `(open, plus, minus, H)` in an `rgba32uint` target.

use std::fmt::Write;

use super::grid::{Slice, lerp};
use crate::core::expr::wgsl::{self, HELPERS};
use crate::core::model::measure::NormKind;
use crate::core::model::system::{Loop, System};

/// Bytes of the uniform buffer before its values (see [`map_uniforms`]).
pub const UNIFORM_HEAD_BYTES: usize = 48;

/// The documented agreement of the GPU map with the f64 one, relative to 1 + the largest
/// absolute row sum of the (weighted) Jacobians at the point.
pub const GPU_TOLERANCE: f64 = 1e-3;

/// Sweeps of the Jacobi eigenvalue iteration for μ2 with n ≥ 4, at most: it stops once the
/// off-diagonal part's absolute sum is [`JACOBI_STOP`] of the whole's (then every diagonal
/// entry is within that of an eigenvalue, by Weyl's inequality), usually after 3 or 4.
pub const JACOBI_SWEEPS: u32 = 12;

/// The Jacobi iteration's stopping threshold, relative to Σ|s_ij| (far inside
/// [`GPU_TOLERANCE`]).
pub const JACOBI_STOP: f32 = 1e-6;

/// Why a system has no GPU map (the CPU one is used).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ShaderError {
    /// The slice's axes are not states of the system.
    #[error("the slice's axes ({ax}, {ay}) are not states of a {n}-state system")]
    Axes {
        /// Horizontal axis.
        ax: usize,
        /// Vertical axis.
        ay: usize,
        /// States.
        n: usize,
    },
}

/// What the fragment shader writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outputs {
    /// The colour only (the app's preview: the image stays on the GPU).
    Colour,
    /// The colour and the maps' f32 bits (read back: the CLI, the tests).
    Maps,
}

/// A generated shader and what it was generated for.
#[derive(Debug, Clone, PartialEq)]
pub struct MapShader {
    /// The WGSL source (entry points `vs_main` and `fs_main`).
    pub source: String,
    /// Number of states.
    pub n: usize,
    /// The values of the expressions' constants (the first values of the uniforms).
    pub constants: Vec<f64>,
    /// What it writes.
    pub outputs: Outputs,
}

impl MapShader {
    /// Size of its uniform buffer in bytes.
    pub fn uniform_bytes(&self) -> usize {
        UNIFORM_HEAD_BYTES + 16 * value_vectors(self.constants.len() + self.n)
    }
}

/// `vec4`s holding `values` f32s (at least one: WGSL has no empty arrays).
fn value_vectors(values: usize) -> usize {
    values.div_ceil(4).max(1)
}

/// The uniforms of one draw besides the grid and the values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapUniforms {
    /// Columns.
    pub nx: u32,
    /// Rows.
    pub ny: u32,
    /// c̄, added to the shown μ and to the automatic H.
    pub c_bar: f32,
    /// 1 / the colour map's scale.
    pub inv_scale: f32,
    /// Whether the closed loop (F⁺ where H > 0, F⁻ elsewhere) is shown.
    pub closed: bool,
}

/// The first coordinate and the step of an n-point grid over `r` (as [`lerp`]: the middle
/// for one point), in f64 before rounding to f32.
fn grid_axis(r: [f64; 2], n: usize) -> [f32; 2] {
    let x0 = lerp(r, 0, n);
    let dx = if n <= 1 { 0.0 } else { lerp(r, 1, n) - x0 };
    [x0 as f32, dx as f32]
}

/// The uniform buffer of one draw of `shader` over `slice` ([`MapShader::uniform_bytes`]
/// long): the head (`nx, ny, c̄, 1/scale, closed`, padding, `x0, dx, y0, dy`), then the
/// expressions' constants and the slice's base state, all f32, zero-padded to a `vec4`.
pub fn map_uniforms(shader: &MapShader, u: MapUniforms, slice: &Slice) -> Vec<u8> {
    let [x0, dx] = grid_axis(slice.x, u.nx as usize);
    let [y0, dy] = grid_axis(slice.y, u.ny as usize);
    let head = [
        u.nx,
        u.ny,
        u.c_bar.to_bits(),
        u.inv_scale.to_bits(),
        u32::from(u.closed),
        0,
        0,
        0,
        x0.to_bits(),
        dx.to_bits(),
        y0.to_bits(),
        dy.to_bits(),
    ];
    let constants = shader.constants.iter().map(|&c| (c as f32).to_bits());
    let base = slice.base.iter().map(|&b| (b as f32).to_bits());
    let mut words: Vec<u32> = head.into_iter().chain(constants).chain(base).collect();
    words.resize(shader.uniform_bytes() / 4, 0);
    words.iter().flat_map(|w| w.to_le_bytes()).collect()
}

/// The shader of `sys` over a slice with the axes of `slice`, writing `outputs`.
pub fn map_shader(sys: &System, slice: &Slice, outputs: Outputs) -> Result<MapShader, ShaderError> {
    let n = sys.n;
    if slice.ax >= n || slice.ay >= n {
        return Err(ShaderError::Axes {
            ax: slice.ax,
            ay: slice.ay,
            n,
        });
    }
    let loops = [Loop::Open, Loop::Plus, Loop::Minus];
    let mut roots: Vec<_> = loops
        .iter()
        .flat_map(|&l| sys.jacobian_nodes(l).iter().copied())
        .collect();
    roots.extend(sys.typed_h());
    // The uncertain parameters at their nominal values, as the point evaluators take them.
    let nominal = sys.nominal_params();
    let var = |i: u32| match (i as usize).checked_sub(n) {
        Some(j) => format!("({:e})", nominal.get(j).copied().unwrap_or(0.0) as f32),
        None => format!("x[{i}]"),
    };
    let constant = |k: usize| value(k);
    let names = wgsl::Names {
        var: &var,
        constant: Some(&constant),
    };
    let emitted = wgsl::emit(sys.graph(), &roots, &names, "    ");
    let mut src = prelude(sys, emitted.constants.len());
    src.push_str(HELPERS);
    src.push_str(&measure(sys));
    src.push_str(COLOUR);
    src.push_str(&entry(sys, slice, &emitted, outputs));
    Ok(MapShader {
        source: src,
        n,
        constants: emitted.constants,
        outputs,
    })
}

/// The WGSL expression of the `k`-th value of the uniforms.
fn value(k: usize) -> String {
    format!("win.values[{}].{}", k / 4, ["x", "y", "z", "w"][k % 4])
}

/// Constants, the uniforms, the full-window triangle and the finiteness tests.
fn prelude(sys: &System, n_constants: usize) -> String {
    let n = sys.n;
    format!(
        r#"const N: u32 = {n}u;
const NC: u32 = {n_constants}u;
const NN: u32 = {nn}u;
const JACOBI_SWEEPS: u32 = {JACOBI_SWEEPS}u;
const JACOBI_STOP: f32 = {JACOBI_STOP:e};

struct Uniforms {{
    nx: u32,
    ny: u32,
    c_bar: f32,
    inv_scale: f32,
    closed: u32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
    // x0, dx, y0, dy
    grid: vec4<f32>,
    // the constants, then the base state
    values: array<vec4<f32>, {vectors}>,
}}

@group(0) @binding(0) var<uniform> win: Uniforms;

fn value_(k: u32) -> f32 {{ return win.values[k / 4u][k % 4u]; }}

// One triangle over the whole target.
@vertex
fn vs_main(@builtin(vertex_index) v: u32) -> @builtin(position) vec4<f32> {{
    let p = vec2<f32>(f32((v << 1u) & 2u), f32(v & 2u));
    return vec4<f32>(p * 2.0 - 1.0, 0.0, 1.0);
}}

fn is_nan_(v: f32) -> bool {{ return (bitcast<u32>(v) & 0x7fffffffu) > 0x7f800000u; }}
fn finite_(v: f32) -> bool {{ return (bitcast<u32>(v) & 0x7f800000u) != 0x7f800000u; }}
fn nan_() -> f32 {{ return bitcast<f32>(0x7fc00000u); }}
fn max_nan_(a: f32, b: f32) -> f32 {{
    if (is_nan_(a) || is_nan_(b)) {{ return nan_(); }}
    return max(a, b);
}}
"#,
        nn = n * n,
        vectors = value_vectors(n_constants + n)
    )
}

/// `transform_` (W A W⁻¹, or A itself) and `mu_` for the system's norm.
fn measure(sys: &System) -> String {
    let n = sys.n;
    let mut s = String::new();
    match sys.norm.weight() {
        Some((w, wi)) => s.push_str(&transform(w, wi, n)),
        None => s.push_str("\nfn transform_(a: array<f32, NN>) -> array<f32, NN> { return a; }\n"),
    }
    s.push_str(match (sys.norm.kind, n) {
        (NormKind::One, _) => MU_SUMS_COLUMNS,
        (NormKind::Inf, _) => MU_SUMS_ROWS,
        (NormKind::Two, 1) => "fn mu_(a: array<f32, NN>) -> f32 { var m = a; return m[0]; }\n",
        (NormKind::Two, 2) => MU2_2,
        (NormKind::Two, 3) => MU2_3,
        (NormKind::Two, _) => MU2_JACOBI,
    });
    s
}

/// `transform_`: W A W⁻¹ written out with W's and W⁻¹'s entries as literals, their zeros
/// left out (a metric's W is triangular, a diagonal one diagonal).
fn transform(w: &[f64], wi: &[f64], n: usize) -> String {
    // Σ_k l(i, k) r(k, j), the zero terms of the literal side dropped.
    let product = |left: &dyn Fn(usize, usize) -> String,
                   right: &dyn Fn(usize, usize) -> String,
                   i: usize,
                   j: usize| {
        let terms: Vec<String> = (0..n)
            .filter_map(|k| {
                let (l, r) = (left(i, k), right(k, j));
                (l != "0e0f" && r != "0e0f").then(|| format!("{l} * {r}"))
            })
            .collect();
        if terms.is_empty() {
            "0.0".to_string()
        } else {
            terms.join(" + ")
        }
    };
    let mut s = String::from(
        "\nfn transform_(a: array<f32, NN>) -> array<f32, NN> {\n    var m = a;\n    var t: array<f32, NN>;\n    var b: array<f32, NN>;\n",
    );
    let w_lit = |i: usize, k: usize| wgsl::literal(w[i * n + k]);
    let wi_lit = |k: usize, j: usize| wgsl::literal(wi[k * n + j]);
    let a_ref = |k: usize, j: usize| format!("m[{}]", k * n + j);
    let t_ref = |i: usize, k: usize| format!("t[{}]", i * n + k);
    for i in 0..n {
        for j in 0..n {
            let _ = writeln!(
                s,
                "    t[{}] = {};",
                i * n + j,
                product(&w_lit, &a_ref, i, j)
            );
        }
    }
    for i in 0..n {
        for j in 0..n {
            let _ = writeln!(
                s,
                "    b[{}] = {};",
                i * n + j,
                product(&t_ref, &wi_lit, i, j)
            );
        }
    }
    s.push_str("    return b;\n}\n");
    s
}

/// μ1: the largest of the columns' a_jj + Σ_{i≠j} |a_ij|.
const MU_SUMS_COLUMNS: &str = r#"
fn mu_(a: array<f32, NN>) -> f32 {
    var m = a;
    var best = bitcast<f32>(0xff800000u);
    for (var j = 0u; j < N; j++) {
        var s = m[j * N + j];
        for (var i = 0u; i < N; i++) { if (i != j) { s = s + abs(m[i * N + j]); } }
        best = max_nan_(best, s);
    }
    return best;
}
"#;

/// μ∞: the largest of the rows' a_ii + Σ_{j≠i} |a_ij|.
const MU_SUMS_ROWS: &str = r#"
fn mu_(a: array<f32, NN>) -> f32 {
    var m = a;
    var best = bitcast<f32>(0xff800000u);
    for (var i = 0u; i < N; i++) {
        var s = m[i * N + i];
        for (var j = 0u; j < N; j++) { if (i != j) { s = s + abs(m[i * N + j]); } }
        best = max_nan_(best, s);
    }
    return best;
}
"#;

/// μ2 for n = 2: the mean of the diagonal plus the half-spread's hypotenuse.
const MU2_2: &str = r#"
fn mu_(a: array<f32, NN>) -> f32 {
    var m = a;
    let mean = 0.5 * (m[0] + m[3]);
    let d = 0.5 * (m[0] - m[3]);
    let o = 0.5 * (m[1] + m[2]);
    return mean + sqrt(d * d + o * o);
}
"#;

/// μ2 for n = 3: the top eigenvalue of the symmetric part, trigonometrically (as the CPU's
/// closed form, without its switch to the eigen-solver near a double eigenvalue).
const MU2_3: &str = r#"
fn mu_(a: array<f32, NN>) -> f32 {
    var m = a;
    let a11 = m[0];
    let a22 = m[4];
    let a33 = m[8];
    let a12 = 0.5 * (m[1] + m[3]);
    let a13 = 0.5 * (m[2] + m[6]);
    let a23 = 0.5 * (m[5] + m[7]);
    let p1 = a12 * a12 + a13 * a13 + a23 * a23;
    let q = (a11 + a22 + a33) / 3.0;
    if (!finite_(p1) || !finite_(q)) { return nan_(); }
    let p2 = (a11 - q) * (a11 - q) + (a22 - q) * (a22 - q) + (a33 - q) * (a33 - q) + 2.0 * p1;
    if (p2 <= 0.0) { return q; }
    let p = sqrt(p2 / 6.0);
    let b11 = (a11 - q) / p;
    let b22 = (a22 - q) / p;
    let b33 = (a33 - q) / p;
    let b12 = a12 / p;
    let b13 = a13 / p;
    let b23 = a23 / p;
    let det = b11 * (b22 * b33 - b23 * b23) - b12 * (b12 * b33 - b23 * b13)
        + b13 * (b12 * b23 - b22 * b13);
    let r = clamp(det / 2.0, -1.0, 1.0);
    return q + 2.0 * p * cos(acos(r) / 3.0);
}
"#;

/// μ2 for n ≥ 4: the largest diagonal entry once cyclic Jacobi rotations have made the
/// symmetric part diagonal (Numerical Recipes' rotation, t = tan θ the smaller root).
const MU2_JACOBI: &str = r#"
fn mu_(a: array<f32, NN>) -> f32 {
    var m = a;
    var s: array<f32, NN>;
    var size = 0.0;
    for (var i = 0u; i < N; i++) {
        for (var j = 0u; j < N; j++) {
            let v = 0.5 * (m[i * N + j] + m[j * N + i]);
            if (!finite_(v)) { return nan_(); }
            s[i * N + j] = v;
            size = size + abs(v);
        }
    }
    for (var sweep = 0u; sweep < JACOBI_SWEEPS; sweep++) {
        var off = 0.0;
        for (var p = 0u; p < N; p++) {
            for (var q = p + 1u; q < N; q++) { off = off + abs(s[p * N + q]); }
        }
        // Weyl: the diagonal is then within `off` of the eigenvalues.
        if (off <= JACOBI_STOP * size) { break; }
        for (var p = 0u; p < N; p++) {
            for (var q = p + 1u; q < N; q++) {
                let apq = s[p * N + q];
                if (apq == 0.0) { continue; }
                let theta = (s[q * N + q] - s[p * N + p]) / (2.0 * apq);
                let sg = select(-1.0, 1.0, theta >= 0.0);
                let t = sg / (abs(theta) + sqrt(theta * theta + 1.0));
                let c = 1.0 / sqrt(t * t + 1.0);
                let sn = t * c;
                for (var k = 0u; k < N; k++) {
                    let skp = s[k * N + p];
                    let skq = s[k * N + q];
                    s[k * N + p] = c * skp - sn * skq;
                    s[k * N + q] = sn * skp + c * skq;
                }
                for (var k = 0u; k < N; k++) {
                    let spk = s[p * N + k];
                    let sqk = s[q * N + k];
                    s[p * N + k] = c * spk - sn * sqk;
                    s[q * N + k] = sn * spk + c * sqk;
                }
            }
        }
    }
    var best = s[0];
    for (var i = 1u; i < N; i++) { best = max(best, s[i * N + i]); }
    return best;
}
"#;

/// The heatmap's diverging map (as `ui::colormap::diverging`: blue below −c̄, white at it,
/// red above, magenta where undefined; channels truncated to 8 bits as there). The values
/// are the sRGB-encoded bytes themselves, as in egui's own textures (`rgba8unorm`).
const COLOUR: &str = r#"
fn colour_(v: f32) -> vec4<f32> {
    if (!finite_(v)) { return vec4<f32>(1.0, 0.0, 1.0, 1.0); }
    let t = clamp(v * win.inv_scale, -1.0, 1.0);
    let w = select(pow(abs(t), 0.8), 0.0, t == 0.0);
    let end = select(vec3<f32>(178.0, 24.0, 43.0), vec3<f32>(33.0, 102.0, 172.0), t < 0.0);
    let c = vec3<f32>(247.0) + (end - vec3<f32>(247.0)) * w;
    return vec4<f32>(floor(c) / 255.0, 1.0);
}
"#;

/// The fragment entry point: the pixel's state, the Jacobians, the measures, H, the colour
/// (and the maps).
fn entry(sys: &System, slice: &Slice, e: &wgsl::Emitted, outputs: Outputs) -> String {
    let n = sys.n;
    let nn = n * n;
    let mut s = String::new();
    let returns = match outputs {
        Outputs::Colour => "@location(0) vec4<f32>",
        Outputs::Maps => {
            s.push_str("\nstruct Out {\n    @location(0) colour: vec4<f32>,\n    @location(1) maps: vec4<u32>,\n}\n");
            "Out"
        }
    };
    let _ = write!(
        s,
        r#"
@fragment
fn fs_main(@builtin(position) pos: vec4<f32>) -> {returns} {{
    let ix = u32(pos.x);
    let iy = win.ny - 1u - u32(pos.y);
    var x: array<f32, N>;
    for (var k = 0u; k < N; k++) {{ x[k] = value_(NC + k); }}
    x[{ax}] = win.grid.x + f32(ix) * win.grid.y;
"#,
        ax = slice.ax
    );
    if slice.ay != slice.ax {
        let _ = writeln!(
            s,
            "    x[{}] = win.grid.z + f32(iy) * win.grid.w;",
            slice.ay
        );
    }
    s.push_str(&e.body);
    let _ = writeln!(s, "    var a: array<f32, NN>;");
    for (k, name) in ["open", "plus", "minus"].iter().enumerate() {
        for (i, out) in e.outputs[k * nn..(k + 1) * nn].iter().enumerate() {
            let _ = writeln!(s, "    a[{i}] = {out};");
        }
        let _ = writeln!(s, "    let mu_{name} = mu_(transform_(a));");
    }
    match e.outputs.get(3 * nn) {
        Some(h) => {
            let _ = writeln!(s, "    let h = {h};");
        }
        None => s.push_str("    let h = mu_open + win.c_bar;\n"),
    }
    s.push_str(
        r#"    let closed = select(mu_minus, mu_plus, h > 0.0);
    let shown = select(mu_open, closed, win.closed != 0u) + win.c_bar;
"#,
    );
    s.push_str(match outputs {
        Outputs::Colour => "    return colour_(shown);\n}\n",
        Outputs::Maps => {
            "    let bits = vec4<u32>(bitcast<u32>(mu_open), bitcast<u32>(mu_plus), bitcast<u32>(mu_minus), bitcast<u32>(h));\n    return Out(colour_(shown), bits);\n}\n"
        }
    });
    s
}
