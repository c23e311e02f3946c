//! The kept pairs' data as the user saves it: CSV, numbers as [`crate::ui::number`] writes
//! them (the shortest decimal that reads back as the same float).

use crate::jobs::pairs::PairResult;

/// The pair's trajectories as CSV: one row per sample of x (y shares the sample times),
/// with the mode, the states, the inputs and H of both.
pub fn trajectory_csv(p: &PairResult) -> String {
    let sc = &p.system.scenario;
    let mut cols = vec!["t".to_string()];
    for who in ["x", "y"] {
        cols.push(format!("{who}_mode"));
        cols.extend(sc.states.iter().map(|s| format!("{who}_{s}")));
        cols.extend((1..=p.system.m).map(|k| format!("{who}_u{k}")));
        cols.push(format!("{who}_H"));
    }
    let mut out = cols.join(",");
    out.push('\n');
    let rows = p.x.t.len().min(p.y.t.len());
    for i in 0..rows {
        let mut row = vec![super::number(p.x.t[i])];
        for (tr, h) in [(&p.x, &p.h[0]), (&p.y, &p.h[1])] {
            row.push(format!("{:?}", tr.modes[i]).to_lowercase());
            row.extend(tr.states[i].iter().map(|v| super::number(*v)));
            row.extend(tr.u[i].iter().map(|v| super::number(*v)));
            row.push(super::number(h[i]));
        }
        out.push_str(&row.join(","));
        out.push('\n');
    }
    out
}
