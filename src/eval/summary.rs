//! Summaries of an evaluation: one row per variant (agent mix and ablation), written as
//! Markdown, CSV and an SVG bar chart.

use std::collections::BTreeMap;

use super::{EpisodeOutcome, EpisodeRecord, EvalOptions};
use crate::eval::AgentResult;
use crate::scene::Scene;
use crate::sim::Outcome;

/// Mean and sample standard deviation of the values present. Equal when both have the
/// same count and values, also when both have none (NaN mean and deviation).
#[derive(Debug, Clone, Copy)]
pub struct Stat {
    /// Number of finite values.
    pub n: usize,
    /// Their mean (NaN when `n == 0`).
    pub mean: f64,
    /// Their sample standard deviation (0 when `n == 1`, NaN when `n == 0`).
    pub std: f64,
}

impl PartialEq for Stat {
    fn eq(&self, other: &Self) -> bool {
        let same = |a: f64, b: f64| a == b || (a.is_nan() && b.is_nan());
        self.n == other.n && same(self.mean, other.mean) && same(self.std, other.std)
    }
}

impl Stat {
    /// The statistics of the finite values among `values` (NaN and infinities are skipped).
    pub fn of(values: impl IntoIterator<Item = f64>) -> Self {
        let v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
        let n = v.len();
        if n == 0 {
            return Stat {
                n,
                mean: f64::NAN,
                std: f64::NAN,
            };
        }
        let mean = v.iter().sum::<f64>() / n as f64;
        let std = if n > 1 {
            (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        Stat { n, mean, std }
    }
}

/// Reads one metric of one agent (`None` when the agent has no value for it).
pub type MetricFn = fn(&AgentResult) -> Option<f64>;
/// The agent metrics summarised, in column order: (name, unit, value of one agent).
pub const METRICS: &[(&str, &str, MetricFn)] = &[
    ("time_to_goal", "s", |a| a.time_to_goal),
    ("extra_time", "s", |a| a.extra_time),
    ("path_length", "m", |a| Some(a.path_length)),
    ("path_efficiency", "", |a| a.path_efficiency),
    ("min_agent_clearance", "m", |a| a.min_agent_clearance),
    ("min_obstacle_clearance", "m", |a| a.min_obstacle_clearance),
    ("stalled_time", "s", |a| Some(a.stalled_time)),
    ("deadlock_time", "s", |a| Some(a.deadlock_time)),
    ("jerk_rms", "m/s^3", |a| a.jerk_rms),
    ("ade", "m", |a| a.ade),
    ("fde", "m", |a| a.fde),
];

/// One variant's row.
#[derive(Debug, Clone, PartialEq)]
pub struct VariantSummary {
    /// The variant's label (mix and ablations).
    pub variant: String,
    /// Episodes run.
    pub episodes: usize,
    /// Episodes classed [`EpisodeOutcome::Success`].
    pub success: usize,
    /// Episodes classed [`EpisodeOutcome::Collision`].
    pub collision: usize,
    /// Episodes classed [`EpisodeOutcome::Timeout`].
    pub timeout: usize,
    /// Agents in all episodes.
    pub agents: usize,
    /// Those of them that reached their goals.
    pub agents_reached: usize,
    /// Per entry of [`METRICS`], over all agents of all episodes.
    pub metrics: Vec<Stat>,
}

impl VariantSummary {
    /// `count / episodes`, e.g. the success rate for `count = success`; NaN without
    /// episodes.
    pub fn rate(&self, count: usize) -> f64 {
        if self.episodes == 0 {
            f64::NAN
        } else {
            count as f64 / self.episodes as f64
        }
    }

    /// The 95% Wilson score interval of the rate `count / episodes`.
    pub fn interval(&self, count: usize) -> (f64, f64) {
        wilson_interval(count, self.episodes)
    }
}

/// The 95% Wilson score interval `(low, high)` of a rate of `k` successes in `n` trials
/// (NaN for `n = 0`). Unlike the normal approximation it stays inside [0, 1] and is not
/// empty at 0 or `n` successes: 20/20 gives 84-100%, 17/20 gives 64-95%.
pub fn wilson_interval(k: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    const Z: f64 = 1.959_963_984_540_054; // two-sided 95% normal quantile
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let z2 = Z * Z;
    let denom = 1.0 + z2 / n;
    let centre = (p + z2 / (2.0 * n)) / denom;
    let half = Z * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt() / denom;
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// One row per variant in `order`, from the records (sorted by variant and seed).
pub fn summarise(order: &[String], records: &[EpisodeRecord]) -> Vec<VariantSummary> {
    order
        .iter()
        .map(|v| {
            let rs: Vec<&EpisodeRecord> = records.iter().filter(|r| &r.variant == v).collect();
            let count = |o: EpisodeOutcome| rs.iter().filter(|r| r.outcome == o).count();
            let agents: Vec<&AgentResult> = rs.iter().flat_map(|r| &r.agents).collect();
            VariantSummary {
                variant: v.clone(),
                episodes: rs.len(),
                success: count(EpisodeOutcome::Success),
                collision: count(EpisodeOutcome::Collision),
                timeout: count(EpisodeOutcome::Timeout),
                agents: agents.len(),
                agents_reached: agents
                    .iter()
                    .filter(|a| a.outcome == Outcome::Reached)
                    .count(),
                metrics: METRICS
                    .iter()
                    .map(|(_, _, f)| Stat::of(agents.iter().filter_map(|a| f(a))))
                    .collect(),
            }
        })
        .collect()
}

fn num(x: f64, p: usize) -> String {
    if x.is_finite() {
        format!("{x:.p$}")
    } else {
        String::new()
    }
}

/// `summary.csv`: a header and one row per variant.
pub fn csv(rows: &[VariantSummary]) -> String {
    let mut head = vec![
        "variant",
        "episodes",
        "success",
        "collision",
        "timeout",
        "success_rate",
        "collision_rate",
        "timeout_rate",
        "agents",
        "agents_reached",
    ]
    .into_iter()
    .map(String::from)
    .collect::<Vec<_>>();
    for (m, _, _) in METRICS {
        head.push(format!("{m}_mean"));
        head.push(format!("{m}_std"));
    }
    // Appended, so that the columns before keep their positions.
    head.push("success_ci95_low".into());
    head.push("success_ci95_high".into());
    let mut out = head.join(",") + "\n";
    for r in rows {
        let mut cells = vec![
            format!("\"{}\"", r.variant.replace('"', "\"\"")),
            r.episodes.to_string(),
            r.success.to_string(),
            r.collision.to_string(),
            r.timeout.to_string(),
            num(r.rate(r.success), 4),
            num(r.rate(r.collision), 4),
            num(r.rate(r.timeout), 4),
            r.agents.to_string(),
            r.agents_reached.to_string(),
        ];
        for s in &r.metrics {
            cells.push(num(s.mean, 4));
            cells.push(num(s.std, 4));
        }
        let (lo, hi) = r.interval(r.success);
        cells.push(num(lo, 4));
        cells.push(num(hi, 4));
        out += &(cells.join(",") + "\n");
    }
    out
}

impl EvalOptions {
    /// The command line that reproduces this evaluation.
    pub fn command_line(&self) -> String {
        let mut s = format!("ipgsim eval {}", self.scene);
        for m in &self.mixes {
            s += &format!(" --mix {}", m.join(","));
        }
        if let Some(n) = self.agents {
            s += &format!(" --agents {n}");
        }
        s += &format!(" --seeds {}..{}", self.seeds.start, self.seeds.end);
        for a in &self.ablate {
            s += &format!(" --ablate {a}");
        }
        if let Some(n) = self.steps {
            s += &format!(" --steps {n}");
        }
        if !self.solo {
            s += " --no-solo";
        }
        if let Some(r) = &self.recording {
            s += &format!(" --recording {}", r.display());
        }
        s + &format!(" --out {}", self.out.display())
    }
}

/// `summary.md`: outcome counts, metric means ± standard deviations, and outcomes per
/// agent profile.
pub fn markdown(
    scene: &Scene,
    opts: &EvalOptions,
    rows: &[VariantSummary],
    records: &[EpisodeRecord],
) -> String {
    let mut s = format!(
        "# Evaluation of `{}`\n\n`{}`\n\nSeeds {}..{} (end excluded), {} agents per episode, at most {} steps of {} s.\n\n",
        scene.name,
        opts.command_line(),
        opts.seeds.start,
        opts.seeds.end,
        opts.agents
            .map(|n| n.to_string())
            .unwrap_or_else(|| scene.agents.len().to_string()),
        scene.settings.max_steps,
        scene.settings.dt
    );
    s += "## Episodes\n\nAn episode is a success when every agent reaches its goal, a collision when any agent collides, a timeout otherwise. The interval is the 95% Wilson score interval of the success rate: two variants whose intervals overlap widely are not shown to differ by these seeds.\n\n";
    s += "| variant | episodes | success | success 95% interval | collision | timeout | agents reached |\n|---|---:|---:|---:|---:|---:|---:|\n";
    for r in rows {
        let (lo, hi) = r.interval(r.success);
        s += &format!(
            "| {} | {} | {}/{} ({}) | {}-{} | {}/{} ({}) | {}/{} ({}) | {}/{} |\n",
            r.variant,
            r.episodes,
            r.success,
            r.episodes,
            pct(r.rate(r.success)),
            pct(lo).trim_end_matches('%'),
            pct(hi),
            r.collision,
            r.episodes,
            pct(r.rate(r.collision)),
            r.timeout,
            r.episodes,
            pct(r.rate(r.timeout)),
            r.agents_reached,
            r.agents
        );
    }
    s += "\n## Agent metrics (mean ± standard deviation over agents; see docs/metrics.md)\n\n| variant |";
    // Columns no variant has a value of (the displacement errors without a recording)
    // are left out.
    let shown: Vec<usize> = (0..METRICS.len())
        .filter(|&k| k < METRICS.len() - 2 || rows.iter().any(|r| r.metrics[k].n > 0))
        .collect();
    for (m, unit, _) in shown.iter().map(|&k| &METRICS[k]) {
        if unit.is_empty() {
            s += &format!(" {m} |");
        } else {
            s += &format!(" {m} ({unit}) |");
        }
    }
    s += "\n|---|";
    s += &"---:|".repeat(shown.len());
    s += "\n";
    for r in rows {
        s += &format!("| {} |", r.variant);
        for st in shown.iter().map(|&k| &r.metrics[k]) {
            if st.n == 0 {
                s += " - |";
            } else {
                s += &format!(" {:.2} ± {:.2} |", st.mean, st.std);
            }
        }
        s += "\n";
    }
    s += "\n## Agents by profile\n\nAn agent *struck* another when, at its first collision with an agent, it was moving toward that agent faster than the stall speed (`impact_speed`, docs/metrics.md); the others of that column stood or were moving away.\n\n| variant | profile | agents | reached | collided | timeout | struck another |\n|---|---|---:|---:|---:|---:|---:|\n";
    for r in rows {
        // reached, collided, timeout, struck another
        let mut by: BTreeMap<String, [usize; 4]> = BTreeMap::new();
        for rec in records.iter().filter(|x| x.variant == r.variant) {
            for a in &rec.agents {
                // Profiles read from files are absolute paths: show their names.
                let key = a.profile.as_deref().map_or(a.planner.clone(), |p| {
                    std::path::Path::new(p)
                        .file_stem()
                        .map_or(p.to_string(), |s| s.to_string_lossy().into_owned())
                });
                let c = by.entry(key).or_default();
                c[match a.outcome {
                    Outcome::Reached => 0,
                    Outcome::Collided => 1,
                    Outcome::Timeout => 2,
                }] += 1;
                if a.impact_speed.is_some_and(|v| v > opts.metrics.stall_speed) {
                    c[3] += 1;
                }
            }
        }
        for (p, c) in by {
            s += &format!(
                "| {} | {} | {} | {} | {} | {} | {} |\n",
                r.variant,
                p,
                c[..3].iter().sum::<usize>(),
                c[0],
                c[1],
                c[2],
                c[3]
            );
        }
    }
    let failed: Vec<String> = records
        .iter()
        .filter(|r| r.outcome != EpisodeOutcome::Success)
        .map(|r| format!("`{}` seed {} ({:?})", r.variant, r.seed, r.outcome).to_lowercase())
        .collect();
    if !failed.is_empty() {
        s += &format!(
            "\n## Episodes that did not succeed\n\n{}\n\nReplay one with `ipgsim sample {} --seed N [--mix ...] [--ablate ...] --out s.yaml && ipgsim run s.yaml`.\n",
            failed.join(", "),
            opts.scene
        );
    }
    s
}

fn pct(x: f64) -> String {
    if x.is_finite() {
        format!("{:.0}%", 100.0 * x)
    } else {
        "-".into()
    }
}

/// `summary.svg`: one horizontal bar per variant, split into success, collision and
/// timeout shares.
pub fn svg(title: &str, rows: &[VariantSummary]) -> String {
    let (label_w, bar_w, row_h, top) = (240.0, 420.0, 30.0, 48.0);
    let width = label_w + bar_w + 90.0;
    let height = top + row_h * rows.len() as f64 + 40.0;
    let esc = |t: &str| {
        t.replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;")
    };
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width}\" height=\"{height}\" viewBox=\"0 0 {width} {height}\" font-family=\"sans-serif\" font-size=\"13\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
         <text x=\"10\" y=\"22\" font-size=\"15\" font-weight=\"bold\">{}: episode outcomes</text>\n",
        esc(title)
    );
    let parts = [
        ("success", "#2e9d4f"),
        ("collision", "#d62728"),
        ("timeout", "#9e9e9e"),
    ];
    for (k, (name, colour)) in parts.iter().enumerate() {
        let x = 10.0 + 110.0 * k as f64;
        s += &format!(
            "<rect x=\"{x}\" y=\"30\" width=\"12\" height=\"12\" fill=\"{colour}\"/><text x=\"{}\" y=\"41\">{name}</text>\n",
            x + 16.0
        );
    }
    // The whisker's legend, after the colours'.
    s += &format!(
        "<text x=\"{}\" y=\"41\">|-| success 95% interval</text>\n",
        10.0 + 110.0 * parts.len() as f64
    );
    for (i, r) in rows.iter().enumerate() {
        let y = top + row_h * i as f64;
        s += &format!(
            "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{}</text>\n",
            label_w - 8.0,
            y + 19.0,
            esc(&r.variant)
        );
        let mut x = label_w;
        for ((_, colour), count) in parts.iter().zip([r.success, r.collision, r.timeout]) {
            let w = if r.episodes > 0 {
                bar_w * count as f64 / r.episodes as f64
            } else {
                0.0
            };
            if w > 0.0 {
                s += &format!(
                    "<rect x=\"{x:.1}\" y=\"{:.1}\" width=\"{w:.1}\" height=\"{:.1}\" fill=\"{colour}\"/>\n",
                    y + 4.0,
                    row_h - 8.0
                );
            }
            x += w;
        }
        // The success rate's 95% interval: a whisker across the success share's end.
        let (lo, hi) = r.interval(r.success);
        if lo.is_finite() && hi.is_finite() {
            let (x0, x1, ym) = (label_w + bar_w * lo, label_w + bar_w * hi, y + row_h / 2.0);
            s += &format!(
                "<path d=\"M{x0:.1} {:.1}V{:.1}M{x0:.1} {ym:.1}H{x1:.1}M{x1:.1} {:.1}V{:.1}\" stroke=\"black\" stroke-width=\"1.5\" fill=\"none\"><title>success 95% interval {:.0}-{:.0}%</title></path>\n",
                ym - 5.0,
                ym + 5.0,
                ym - 5.0,
                ym + 5.0,
                100.0 * lo,
                100.0 * hi
            );
        }
        s += &format!(
            "<text x=\"{}\" y=\"{}\">{} / {}</text>\n",
            label_w + bar_w + 8.0,
            y + 19.0,
            r.success,
            r.episodes
        );
    }
    s += "</svg>\n";
    s
}

#[cfg(test)]
mod tests {
    use super::wilson_interval;

    #[test]
    fn wilson_interval_matches_hand_computed_values() {
        // (k, n, low, high), from the closed form evaluated by hand to 4 places.
        for (k, n, lo, hi) in [
            (17, 20, 0.6396, 0.9476),
            (19, 20, 0.7639, 0.9911),
            (20, 20, 0.8389, 1.0),
            (0, 20, 0.0, 0.1611),
            (98, 100, 0.9300, 0.9945),
        ] {
            let (l, h) = wilson_interval(k, n);
            assert!(
                (l - lo).abs() < 1e-4 && (h - hi).abs() < 1e-4,
                "{k}/{n}: {l} {h}"
            );
            let p = k as f64 / n as f64;
            assert!(l <= p && p <= h);
        }
        assert!(wilson_interval(0, 0).0.is_nan());
    }
}
