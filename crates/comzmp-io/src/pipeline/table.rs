//! `table.txt`: the results like the paper's Tables II and III, one per condition.

use super::results::*;
use std::fmt::Write as _;

impl Results {
    /// Tables like the paper's Tables II and III, one per condition (`table.txt`).
    pub fn table(&self) -> String {
        let mut o = String::new();
        let ci = |p: &ParamResult, digits: usize| match p.ci95 {
            Some([lo, hi]) => format!("[{lo:.digits$}, {hi:.digits$}]"),
            None => "-".into(),
        };
        let opt = |v: Option<f64>, d: usize| v.map_or("-".into(), |x| format!("{x:.d$}"));
        let num = |v: f64, d: usize| opt(v.is_finite().then_some(v), d);
        for (label, c) in &self.conditions {
            let _ = writeln!(
                o,
                "Condition {label}: method {}, omega {}; {} trials, {} samples; {} bootstrap replicates",
                c.method, c.omega_mode, c.n_trials, c.n_samples, c.bootstrap.replicates
            );
            let _ = writeln!(
                o,
                "  {:<16} {:>10}  {:<22} {:<18} Applied motion types",
                "Parameter", "Identified", "95 % interval", "Status"
            );
            let used = &c.applied_motion_types;
            for (name, p, digits, u) in [
                ("omega (1/s)", &c.omega, 3, &used.omega),
                ("x_Zmin (m)", &c.zmp_min_m, 4, &used.limits),
                ("x_Zmax (m)", &c.zmp_max_m, 4, &used.limits),
                ("k1", &c.k1, 3, &used.gains),
                ("k2 (s)", &c.k2, 3, &used.gains),
                ("reference (m)", &c.reference_m, 4, &used.gains),
                ("delay (s)", &c.delay_s, 3, &used.gains),
            ] {
                let _ = writeln!(
                    o,
                    "  {:<16} {:>10.*}  {:<22} {:<18} {}",
                    name,
                    digits,
                    p.value,
                    ci(p, digits),
                    p.status,
                    u
                );
            }
            let q = |p: &PoleJson| {
                if p.im.abs() > 1e-12 {
                    format!("{:.3}{:+.3}i", p.re, p.im)
                } else {
                    format!("{:.3}", p.re)
                }
            };
            let _ = writeln!(
                o,
                "  poles -omega q: q1 = {}, q2 = {}; damping ratio {}, natural frequency {} rad/s",
                q(&c.q1),
                q(&c.q2),
                opt(c.damping_ratio, 3),
                opt(c.natural_frequency_rad_s, 3)
            );
            let _ = writeln!(
                o,
                "  stable region: {}, {} of the capture strip; samples S1/S2/S3: {}/{}/{}",
                c.region.kind.as_deref().unwrap_or("-"),
                c.region
                    .strip_share
                    .map_or("-".into(), |v| format!("{:.1} %", 100.0 * v)),
                c.samples_per_mode.S1,
                c.samples_per_mode.S2,
                c.samples_per_mode.S3
            );
            let r = &c.residuals;
            let _ = writeln!(
                o,
                "  residuals: RMS acceleration {} m/s^2, RMS ZMP {} mm, 1 - R^2 {}, leave-one-trial-out ZMP {} mm",
                num(r.rms_accel_m_s2, 4),
                num(r.rms_zmp_mm, 2),
                num(r.one_minus_r2, 5),
                opt(r.loto_rms_zmp_mm, 2)
            );
            let p = &r.physical_corr;
            let _ = writeln!(
                o,
                "  Table I corr(eps, w^2 (x - xZ)) {}; with the physical omega: corr with w^2 (x - xZ) {}, xd {}, xdd {}, dxZ/dt {}",
                num(r.table1_corr, 3),
                num(p.plant, 3),
                num(p.xd, 3),
                num(p.xdd, 3),
                num(p.zmp_rate, 3)
            );
            if let Some(d) = &c.omega_by_direction {
                let _ = writeln!(
                    o,
                    "  omega by direction: outward {}, inward {}; difference 95 % interval {}",
                    num(d.outward, 3),
                    num(d.inward, 3),
                    d.difference_ci95
                        .map_or("-".into(), |[a, b]| format!("[{a:.3}, {b:.3}]"))
                );
            }
            for w in &c.warnings {
                let _ = writeln!(o, "  warning: {}", w.line());
            }
            o.push('\n');
        }
        o
    }
}
