//! The data behind each view as CSV, written next to its figure.

use crate::core::analysis::{ConditionsReport, lerp};
use crate::core::verify::certify::Certificate;
use crate::jobs::analysis::Analysis;
use crate::jobs::pairs::PairResult;
use crate::ui::Playground;

use super::View;

/// The data behind a view, as CSV (empty before the first analysis).
pub fn view_data_csv(pg: &Playground, view: View) -> String {
    let Some(an) = &pg.model.analysis else {
        return String::new();
    };
    let names = pg
        .model
        .system
        .as_ref()
        .map(|s| s.scenario.states.clone())
        .unwrap_or_default();
    match view {
        View::Heatmap => heatmap_csv(an, &names),
        View::Certificate => pg
            .model
            .design
            .certificate
            .as_ref()
            .map_or(String::new(), |c| certificate_csv(c, &names)),
        View::Phase | View::Time => pg
            .model
            .pair()
            .map_or(String::new(), crate::ui::csv::trajectory_csv),
        View::Decay => pg.model.pair().map_or(String::new(), decay_csv),
        View::Conditions => pg
            .model
            .conditions
            .as_ref()
            .map_or(String::new(), |c| conditions_csv(&c.report)),
        View::Params => pg.model.sweep.as_ref().map_or(String::new(), params_csv),
    }
}

/// The parameter plane: a row per decided cell (its box on the two axes, verdict, proved
/// rate and its stated gap, and a counterexample's condition).
fn params_csv(map: &crate::ui::SweepMap) -> String {
    let Ok(plane) = &map.plane else {
        return String::new();
    };
    let n = plane.cells;
    let edge = |r, k| crate::core::verify::sweep::edge(r, k, n);
    let mut s = format!(
        "i,j,{x}_lo,{x}_hi,{y}_lo,{y}_hi,verdict,rate,rate_gap,condition\n",
        x = plane.x,
        y = plane.y
    );
    let mut buf = ryu::Buffer::new();
    for c in map.cells.iter().flatten() {
        s.push_str(&format!("{},{},", c.i, c.j));
        for v in [
            edge(plane.x_range, c.i),
            edge(plane.x_range, c.i + 1),
            edge(plane.y_range, c.j),
            edge(plane.y_range, c.j + 1),
        ] {
            push_number(&mut s, &mut buf, v);
            s.push(',');
        }
        s.push_str(c.verdict.as_str());
        for v in [c.rate, c.rate_gap] {
            s.push(',');
            if let Some(v) = v {
                push_number(&mut s, &mut buf, v);
            }
        }
        s.push(',');
        if let Some(ce) = &c.counterexample {
            s.push_str(&ce.condition.to_string());
        }
        s.push('\n');
    }
    s
}

/// Appends a number: the shortest decimal that round-trips, or NaN / inf / -inf.
fn push_number(s: &mut String, buf: &mut ryu::Buffer, v: f64) {
    if v.is_finite() {
        s.push_str(buf.format_finite(v));
    } else {
        s.push_str(if v.is_nan() {
            "NaN"
        } else if v > 0.0 {
            "inf"
        } else {
            "-inf"
        });
    }
}

/// The slice's grid: the two axes, μ of the three Jacobians and H, a row per point.
fn heatmap_csv(an: &Analysis, names: &[String]) -> String {
    let g = &an.mu_open;
    let mut s = String::with_capacity(g.values.len() * 64);
    s.push_str(&format!(
        "{},{},mu_open,mu_plus,mu_minus,H\n",
        names[an.slice.ax], names[an.slice.ay]
    ));
    let mut buf = ryu::Buffer::new();
    for iy in 0..g.ny {
        let y = lerp(an.slice.y, iy, g.ny);
        for ix in 0..g.nx {
            let k = iy * g.nx + ix;
            push_number(&mut s, &mut buf, lerp(an.slice.x, ix, g.nx));
            for v in [
                y,
                g.values[k],
                an.mu_plus.values[k],
                an.mu_minus.values[k],
                an.h.values[k],
            ] {
                s.push(',');
                push_number(&mut s, &mut buf, v);
            }
            s.push('\n');
        }
    }
    s
}

/// The certificate's leaf boxes: corners, verdict and depth.
fn certificate_csv(c: &Certificate, names: &[String]) -> String {
    let lo: Vec<String> = names.iter().map(|n| format!("{n}_lo")).collect();
    let hi: Vec<String> = names.iter().map(|n| format!("{n}_hi")).collect();
    let mut s = format!("{},{},verdict,depth\n", lo.join(","), hi.join(","));
    for b in &c.boxes {
        let v: Vec<String> = b.lo.iter().chain(&b.hi).map(|v| v.to_string()).collect();
        s.push_str(&format!(
            "{},{},{}\n",
            v.join(","),
            b.verdict.as_str(),
            b.depth
        ));
    }
    s
}

/// |x − y| of the pair against the bound K e^{−ct}|x₀ − y₀| (and the open loop's distance).
fn decay_csv(p: &PairResult) -> String {
    let (d, b) = &p.closed;
    let mut s = String::from("t,distance_switched,bound,distance_open_loop\n");
    let d0 = d.value.first().copied().unwrap_or(0.0);
    for i in 0..d.t.len() {
        let open = p
            .open
            .as_ref()
            .and_then(|(_, _, o)| o.value.get(i))
            .map_or(String::new(), |v| v.to_string());
        s.push_str(&format!(
            "{},{},{},{}\n",
            d.t[i],
            d.value[i],
            b.k * d0 * (-b.c * d.t[i]).exp(),
            open
        ));
    }
    s
}

/// A row per condition of Theorem 3.
fn conditions_csv(r: &ConditionsReport) -> String {
    let mut s = String::from("id,holds,worst,limit,points,undefined,at\n");
    for c in &r.conditions {
        let at = c.at.as_ref().map_or(String::new(), |a| {
            a.iter()
                .map(|v| v.to_string())
                .collect::<Vec<_>>()
                .join(" ")
        });
        s.push_str(&format!(
            "{},{},{},{},{},{},{}\n",
            c.id,
            c.holds,
            c.worst.map_or(String::new(), |w| w.to_string()),
            c.limit,
            c.points,
            c.undefined,
            at
        ));
    }
    s
}
