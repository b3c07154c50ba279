//! The text tables `psnn-cli eval` prints: the paper's Table II and a per-run table.

use psnn_cl::metrics::Summary;

use super::Report;

impl Report {
    /// The paper's Table II: #Params (trunk, millions), ACC (%) mean ± SEM, BWT (Eq. 9) mean ± SEM,
    /// grouped into lower bounds, CL methods and upper bounds; N/A where a metric does not apply.
    pub fn table_ii(&self) -> String {
        let seeds = self.methods.iter().map(|m| m.runs.len()).max().unwrap_or(0);
        let mut out = format!(
            "Table II — {seeds} seed(s), mean ± SEM; data: {}\n",
            self.data
        );
        out += &format!(
            "{:<13} {:<11} {:>8}  {:>15}  {:>15}\n",
            "", "Method", "#Params", "ACC (%)", "BWT (Eq. 9)"
        );
        let mut last_group = String::new();
        for m in &self.methods {
            let group = m.method.group().to_string();
            let label = if group != last_group { &group[..] } else { "" };
            last_group.clone_from(&group);
            let acc = match m.acc() {
                Some(s) if s.sem.is_finite() => {
                    format!("{:.2} ± {:.2}", 100.0 * s.mean, 100.0 * s.sem)
                }
                Some(s) => format!("{:.2}", 100.0 * s.mean),
                None => "N/A".into(),
            };
            let bwt = match m.bwt() {
                Some(s) if s.sem.is_finite() => format!("{:+.2} ± {:.2}", s.mean, s.sem),
                Some(s) => format!("{:+.2}", s.mean),
                None => "N/A".into(),
            };
            out += &format!(
                "{:<13} {:<11} {:>7.3}M  {:>15}  {:>15}\n",
                label,
                m.method.name().to_uppercase(),
                m.params as f64 / 1e6,
                acc,
                bwt
            );
        }
        out
    }

    /// A human-readable table (one line per method) plus each run's final accuracy row.
    pub fn table(&self) -> String {
        let pct = |s: Option<Summary>| match s {
            Some(s) if s.sem.is_finite() => {
                format!("{:6.2} ± {:5.2}", 100.0 * s.mean, 100.0 * s.sem)
            }
            Some(s) => format!("{:6.2}        ", 100.0 * s.mean),
            None => "   n/a         ".to_string(),
        };
        let num = |s: Option<Summary>| match s {
            Some(s) if s.sem.is_finite() => format!("{:+.3} ± {:.3}", s.mean, s.sem),
            Some(s) => format!("{:+.3}        ", s.mean),
            None => "  n/a          ".to_string(),
        };
        let mut out = format!("data: {}\n", self.data);
        out += "method       #Params  ACC(%) f32        BWT (Eq.9, /T)   BWT (/(T-1))     ACC(%) fixed     gap\n";
        for m in &self.methods {
            let gap = match (m.acc(), m.acc_fixed()) {
                (Some(a), Some(q)) => format!("{:+.2}", 100.0 * (a.mean - q.mean)),
                _ => "n/a".into(),
            };
            out += &format!(
                "{:<12} {:>7}  {}  {}  {}  {}  {}\n",
                m.method.name(),
                m.params,
                pct(m.acc()),
                num(m.bwt()),
                num(m.bwt_gem()),
                pct(m.acc_fixed()),
                gap
            );
            for r in &m.runs {
                let rows: Vec<String> =
                    r.r.rows
                        .iter()
                        .map(|row| match row {
                            Some(v) => format!(
                                "[{}]",
                                v.iter()
                                    .map(|x| format!("{:.3}", x))
                                    .collect::<Vec<_>>()
                                    .join(" ")
                            ),
                            None => "-".into(),
                        })
                        .collect();
                out += &format!(
                    "    seed {:<4} R = {}  train {:.1}s\n",
                    r.seed,
                    rows.join(" "),
                    r.train_secs.iter().sum::<f64>()
                );
            }
        }
        out
    }
}
