//! The HTML report of an identified session (what `comzmp report`, `run` and `demo` write): the
//! identified controllers with their intervals and statuses (like the paper's Tables II and III),
//! their stable regions with the measured loci (Figs. 6 and 10), per-trial time series, residual
//! maps, bootstrap distributions, the loci of all conditions overlaid (Fig. 9), the warnings, and
//! the provenance; figures also as files beside the report.

use crate::charts::{Histogram, heatmap_svg, histograms_svg, lines_svg, overlay_svg};
use crate::html::{Report, Section, Table, render};
use crate::portrait::{PlotError, PortraitOptions, portrait_png, portrait_svg};
use crate::series::{Series, series_png, series_svg};
use comzmp_core::geometry::Point;
use comzmp_core::identify::{Param, region_of, residual_map};
use comzmp_io::atomic::{WriteError, write_atomic};
use comzmp_io::phase_csv::Locus;
use comzmp_io::pipeline::{ConditionResult, ConditionResults, PoleJson, Results, SessionResults};
use comzmp_io::process::ProcessedTrial;
use comzmp_io::session::Session;
use comzmp_io::simulated::truth::{Truth, TruthCondition};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The measured loci of a condition in the lab frame of the session reference (each trial shifted
/// by its own reference's offset), coloured by motion type.
fn loci_of(r: &ConditionResult) -> Vec<Locus> {
    r.trials
        .iter()
        .enumerate()
        .map(|(j, t)| {
            let shift = r.fit.controller.reference_m - r.fit.trial_reference_m(j);
            Locus {
                label: format!("({})", t.motion.label()),
                trial: t.name.clone(),
                points: t
                    .samples
                    .iter()
                    .step_by(2)
                    .map(|s| -> Point { [s.x_m + shift, s.xd_m_s] })
                    .collect(),
            }
        })
        .collect()
}

/// A number to `digits` decimals, "-" where it is not finite or absent.
pub fn fnum(v: Option<f64>, digits: usize) -> String {
    v.filter(|x| x.is_finite())
        .map_or_else(|| "-".into(), |x| format!("{x:.digits$}"))
}

/// A number as results.json writes it (`null` where it is not finite).
fn json_num(v: f64) -> String {
    serde_json::to_string(&v).unwrap_or_else(|_| "null".into())
}

/// The parameters of a results table: label, parameter, decimals.
pub const TABLE_PARAMS: [(&str, Param, usize); 7] = [
    ("omega (1/s)", Param::Omega, 3),
    ("x_Zmin (m)", Param::ZmpMin, 4),
    ("x_Zmax (m)", Param::ZmpMax, 4),
    ("k1", Param::K1, 3),
    ("k2 (s)", Param::K2, 3),
    ("reference (m)", Param::Reference, 4),
    ("delay (s)", Param::Delay, 3),
];

/// The first five parameters of every condition beside the truth of a simulated session, as
/// aligned text: condition, parameter, truth, identified value, 95 % interval, status.
pub fn truth_table(results: &Results, truth: &Truth) -> String {
    let mut out = format!(
        "{:<22} {:<12} {:>10} {:>10}  {:<22} status\n",
        "condition", "parameter", "truth", "identified", "95 % interval"
    );
    for (label, c) in &results.conditions {
        for (_, p, d) in &TABLE_PARAMS[..5] {
            let v = c.param(*p);
            let ci = v.ci95.map_or_else(
                || "-".into(),
                |[lo, hi]| format!("[{}, {}]", fnum(Some(lo), *d), fnum(Some(hi), *d)),
            );
            let t = truth.conditions.get(label).and_then(|c| c.value(p.key()));
            let _ = writeln!(
                out,
                "{:<22} {:<12} {:>10} {:>10}  {:<22} {}",
                label,
                p.key(),
                fnum(t, *d),
                fnum(Some(v.value), *d),
                ci,
                v.status
            );
        }
    }
    out
}

/// Who wrote a report: the command line and the build's git commit (empty when unknown).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Provenance {
    /// The command that made the report.
    pub command: String,
    /// The git commit of the build, `""` when unknown.
    pub git_commit: String,
}

/// Errors writing a report.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A figure could not be drawn.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// A file could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// A folder could not be created.
    #[error("{path}: cannot create the folder ({source})")]
    Folder {
        /// The folder.
        path: String,
        /// Why.
        source: std::io::Error,
    },
}

fn create_dir(path: &Path) -> Result<(), ReportError> {
    std::fs::create_dir_all(path).map_err(|source| ReportError::Folder {
        path: path.display().to_string(),
        source,
    })
}

/// Write the HTML report of an identified session at `html_path`, with results.json,
/// results.csv, table.txt, switches.csv and figures/ beside it; `truth` (of a simulated session)
/// adds a truth column and marks in the figures. Returns the results file written.
pub fn write_session_report(
    session: &Session,
    processed: &[ProcessedTrial],
    identified: &SessionResults,
    truth: Option<&Truth>,
    provenance: &Provenance,
    html_path: &Path,
) -> Result<Results, ReportError> {
    let session_path = session.path.as_path();
    let st = &identified.settings;
    let (opts, guards, n_boot, seed) = (&st.opts, &st.guards, st.bootstrap, st.seed);
    let results_file = identified.results();
    let results = &identified.conditions;
    let dir = html_path
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."));
    let figures = dir.join("figures");
    create_dir(&figures)?;
    let inputs: Vec<&Path> = session.trials.iter().map(|t| t.file.as_path()).collect();
    let mut sections = vec![Section {
        title: "Summary".into(),
        paragraphs: vec![format!(
            "{} trials of {} in {} condition(s), identified with the {} method (omega {}), 95 % intervals from {} trial-level bootstrap replicates stratified by motion type and side. Positions are lateral, in metres; the limits are relative to the reference.",
            session.trials.len(),
            session_path.display(),
            results.len(),
            opts.method.label(),
            opts.omega.label(),
            n_boot
        )],
        ..Section::default()
    }];
    for r in results {
        let c: &ConditionResults = &results_file.conditions[&r.label];
        let t = truth.and_then(|t| t.conditions.get(&r.label));
        let mut rows = Vec::new();
        for (name, p, d) in TABLE_PARAMS {
            let v = c.param(p);
            let ci = v.ci95.map_or_else(
                || "-".into(),
                |[lo, hi]| format!("[{}, {}]", fnum(Some(lo), d), fnum(Some(hi), d)),
            );
            let mut row = vec![
                name.to_string(),
                fnum(Some(v.value), d),
                ci,
                v.status.replace('_', " "),
            ];
            if let Some(t) = t {
                row.push(fnum(t.value(p.key()), d));
            }
            rows.push(row);
        }
        let mut header = vec![
            "Parameter".to_string(),
            "Identified".into(),
            "95 % interval".into(),
            "Status".into(),
        ];
        if t.is_some() {
            header.push("Truth".into());
        }
        let res = &c.residuals;
        let residuals = Table {
            caption: "Residual analysis (paper Table I and the better-posed checks)".into(),
            header: vec!["Check".into(), "Value".into()],
            rows: vec![
                vec![
                    "RMS acceleration residual (m/s^2)".into(),
                    fnum(Some(res.rms_accel_m_s2), 4),
                ],
                vec![
                    "RMS ZMP residual (mm)".into(),
                    fnum(Some(res.rms_zmp_mm), 2),
                ],
                vec![
                    "1 - R^2 of the ZMP model".into(),
                    fnum(Some(res.one_minus_r2), 5),
                ],
                vec![
                    "Leave-one-trial-out ZMP error (mm)".into(),
                    fnum(res.loto_rms_zmp_mm, 2),
                ],
                vec![
                    "Table I: corr(eps, w^2 (x - xZ))".into(),
                    fnum(Some(res.table1_corr), 3),
                ],
                vec![
                    "corr(eps_phys, w^2 (x - xZ))".into(),
                    fnum(Some(res.physical_corr.plant), 3),
                ],
                vec![
                    "corr(eps_phys, xd)".into(),
                    fnum(Some(res.physical_corr.xd), 3),
                ],
                vec![
                    "corr(eps_phys, xdd)".into(),
                    fnum(Some(res.physical_corr.xdd), 3),
                ],
                vec![
                    "corr(eps_phys, dxZ/dt)".into(),
                    fnum(Some(res.physical_corr.zmp_rate), 3),
                ],
            ],
        };
        let mut figs = condition_figures(r, t, &figures, &inputs, session)?;
        sections.push(Section {
            title: format!("Condition {}", r.label),
            paragraphs: vec![format!(
                "{} trials, {} fitted samples (S1/S2/S3: {}/{}/{}); poles q1 = {}, q2 = {}; damping ratio {}, natural frequency {} rad/s; stable region {} ({} of the capture strip).",
                c.n_trials,
                c.n_samples,
                c.samples_per_mode.S1,
                c.samples_per_mode.S2,
                c.samples_per_mode.S3,
                pole(&c.q1),
                pole(&c.q2),
                fnum(c.damping_ratio, 3),
                fnum(c.natural_frequency_rad_s, 3),
                c.region.kind.as_deref().unwrap_or("-"),
                c.region
                    .strip_share
                    .map_or("-".into(), |v| format!("{:.1} %", 100.0 * v))
            )],
            tables: vec![Table {
                caption: format!(
                    "Identification results, {} (like the paper's Tables II and III)",
                    r.label
                ),
                header,
                rows,
            }],
            figures: figs.drain(..1.min(figs.len())).collect(),
            warnings: c
                .warnings
                .iter()
                .map(|w| w.line())
                .chain(
                    session
                        .trials
                        .iter()
                        .zip(processed)
                        .filter(|(t, _)| t.condition == r.label)
                        .flat_map(|(t, p)| {
                            p.warnings
                                .iter()
                                .map(move |w| format!("processing {}: {w}", t.file_text))
                        }),
                )
                .collect(),
        });
        sections.push(Section {
            title: format!("Condition {}: residuals and trials", r.label),
            tables: vec![residuals],
            figures: figs,
            ..Section::default()
        });
    }
    if results.len() > 1 {
        let groups: Vec<(String, Vec<Vec<Point>>)> = results
            .iter()
            .map(|r| {
                (
                    r.label.clone(),
                    r.trials
                        .iter()
                        .enumerate()
                        .map(|(j, t)| {
                            let refj = r.fit.trial_reference_m(j);
                            t.samples
                                .iter()
                                .step_by(2)
                                .map(|s| -> Point { [s.x_m - refj, s.xd_m_s] })
                                .collect()
                        })
                        .collect(),
                )
            })
            .collect();
        let svg = overlay_svg(
            "Measured loci of every condition, relative to each trial's reference",
            &groups,
            900,
            700,
        )?;
        write_atomic(&figures.join("loci_overlay.svg"), svg.as_bytes(), &inputs)?;
        sections.push(Section {
            title: "All conditions".into(),
            paragraphs: vec![
                "The conditions side by side are the portraits above; here their loci overlaid (paper Fig. 9 in one plane). Also figures/loci_overlay.svg."
                    .into(),
            ],
            figures: vec![(
                "Loci of all trials, coloured by condition.".into(),
                svg,
            )],
            ..Section::default()
        });
    }
    if let Some(section) = sway_section(session, &figures, &inputs)? {
        sections.push(section);
    }
    let mut csv = String::from("condition,parameter,value,ci95_lo,ci95_hi,status\n");
    for (label, c) in &results_file.conditions {
        for p in Param::ALL {
            let v = c.param(p);
            let ci = |k: usize| v.ci95.map_or_else(|| "null".into(), |a| json_num(a[k]));
            let _ = writeln!(
                csv,
                "{label},{},{},{},{},{}",
                p.key(),
                json_num(v.value),
                ci(0),
                ci(1),
                v.status
            );
        }
    }
    write_atomic(&dir.join("results.csv"), csv.as_bytes(), &inputs)?;
    let report = Report {
        title: "comzmp: identification of the lateral standing controller".into(),
        provenance: vec![
            format!("command: {}", provenance.command),
            format!(
                "comzmp {}{}, written {}",
                env!("CARGO_PKG_VERSION"),
                match provenance.git_commit.as_str() {
                    "" => String::new(),
                    c => format!(" (git {c})"),
                },
                utc_now()
            ),
            format!(
                "settings: method {}, omega {}, bootstrap {n_boot}, seed {seed}, guards start {} s, jump {} s, end {} s, switch guard {} s",
                opts.method.label(),
                opts.omega.label(),
                guards.start_s,
                guards.jump_s,
                guards.end_s,
                opts.guard_s
            ),
            format!("session: {}", session_path.display()),
        ],
        sections,
    };
    let mut all = inputs.clone();
    all.push(session_path);
    write_atomic(html_path, render(&report).as_bytes(), &all)?;
    identified.write(&dir, &all)?;
    Ok(results_file)
}

/// The figures of one condition, written to `figures` as files and returned (caption, SVG) for
/// inlining: the identified portrait with the loci, every trial's time series (one per motion
/// type inlined), the residual map and the bootstrap distributions.
fn condition_figures(
    r: &ConditionResult,
    t: Option<&TruthCondition>,
    figures: &Path,
    inputs: &[&Path],
    session: &Session,
) -> Result<Vec<(String, String)>, ReportError> {
    let mut figs = Vec::new();
    if let Some(region) = region_of(&r.fit) {
        let bx = *region.domain();
        let mut po = PortraitOptions::new(bx);
        po.title = Some(format!(
            "{}: identified controller and measured loci",
            r.label
        ));
        po.strip_share = Some(region.area_share(&bx, 400).strip_share);
        let loci = loci_of(r);
        let svg = portrait_svg(&region, &loci, &po)?;
        let png = portrait_png(&region, &loci, &po)?;
        let stem = format!("portrait_{}", sanitize(&r.label));
        write_atomic(&figures.join(format!("{stem}.svg")), svg.as_bytes(), inputs)?;
        write_atomic(&figures.join(format!("{stem}.png")), &png, inputs)?;
        figs.push((
            format!(
                "Phase portrait of the identified controller ({}): stable region (blue), switching lines (red), measured loci coloured by motion type (paper Figs. 6 and 10). Also figures/{stem}.svg and .png.",
                r.label
            ),
            svg,
        ));
    }
    // Every trial's time series as PNG in figures/trials/; one trial of each motion type also
    // inline (and as SVG).
    let trial_dir = figures.join("trials");
    create_dir(&trial_dir)?;
    let pngs: Vec<Result<(String, Vec<u8>), PlotError>> = {
        use rayon::prelude::*;
        (0..r.trials.len())
            .into_par_iter()
            .filter_map(|j| series_of(r, j).map(|s| (j, s)))
            .map(|(j, s)| {
                // The session's unique output name of the trial (its figures never collide).
                let stem = session
                    .trials
                    .iter()
                    .find(|t| t.file_text == r.trials[j].name)
                    .map_or_else(|| format!("trial_{j}"), |t| t.output_stem.clone());
                Ok((
                    format!("{}_{stem}.png", sanitize(&r.label)),
                    series_png(&s, 900, 460)?,
                ))
            })
            .collect()
    };
    for p in pngs {
        let (name, bytes) = p?;
        write_atomic(&trial_dir.join(name), &bytes, inputs)?;
    }
    let mut seen = Vec::new();
    for (j, t) in r.trials.iter().enumerate() {
        if seen.contains(&t.motion) {
            continue;
        }
        let Some(series) = series_of(r, j) else {
            continue;
        };
        seen.push(t.motion);
        let svg = series_svg(&series, 900, 460)?;
        let stem = format!("series_{}_{}", sanitize(&r.label), t.motion.label());
        write_atomic(&figures.join(format!("{stem}.svg")), svg.as_bytes(), inputs)?;
        write_atomic(
            &figures.join(format!("{stem}.png")),
            &series_png(&series, 900, 460)?,
            inputs,
        )?;
        figs.push((
            format!(
                "Trial {} ({}): COM x (black) and ZMP (orange) with the identified limits (red) and the reference (grey); velocity below; modes S1/S2/S3 as red/green/blue bands; grey lines bound the fitted samples. Also figures/{stem}.svg and .png; every trial is in figures/trials/.",
                t.name,
                t.motion.label()
            ),
            svg,
        ));
    }
    // Residual map: RMS ZMP residual over the phase plane (fitted samples, relative to each
    // trial's reference).
    {
        let map = residual_map(&r.fit, &r.trials, 24, 24);
        let (xr, vr) = (map.x_range_m, map.xd_range_m_s);
        let cells: Vec<Vec<Option<f64>>> = map
            .rms_m
            .iter()
            .map(|col| col.iter().map(|c| c.map(|m| m * 1e3)).collect())
            .collect();
        let svg = heatmap_svg(
            &format!("{}: RMS ZMP residual over the phase plane", r.label),
            xr,
            vr,
            &cells,
            "mm",
            900,
            640,
        )?;
        let stem = format!("residual_map_{}", sanitize(&r.label));
        write_atomic(&figures.join(format!("{stem}.svg")), svg.as_bytes(), inputs)?;
        figs.push((
            format!(
                "RMS of the measured minus the predicted ZMP in cells of the phase plane ({}), fitted samples: where the model holds less well. Also figures/{stem}.svg.",
                r.label
            ),
            svg,
        ));
    }
    if !r.replicates.is_empty() {
        let f = &r.fit;
        let b = &r.replicates;
        let panel =
            |name: &str, g: &dyn Fn(&comzmp_core::identify::Fit) -> f64, key: &str| Histogram {
                name: name.to_string(),
                values: b.iter().map(g).collect(),
                estimate: g(f),
                truth: t.and_then(|t| t.value(key)),
            };
        let panels = vec![
            panel("omega (1/s)", &|g| g.controller.omega, "omega"),
            panel("x_Zmin (m)", &|g| g.zmp_min_rel_m(), "zmp_min_m"),
            panel("x_Zmax (m)", &|g| g.zmp_max_rel_m(), "zmp_max_m"),
            panel("k1", &|g| g.controller.k1, "k1"),
            panel("k2 (s)", &|g| g.controller.k2, "k2"),
            panel(
                "reference (m)",
                &|g| g.controller.reference_m,
                "reference_m",
            ),
        ];
        let svg = histograms_svg(
            &format!(
                "{}: {} bootstrap replicates (black: estimate, red: truth)",
                r.label,
                b.len()
            ),
            &panels,
            900,
        )?;
        let stem = format!("bootstrap_{}", sanitize(&r.label));
        write_atomic(&figures.join(format!("{stem}.svg")), svg.as_bytes(), inputs)?;
        figs.push((
            format!(
                "Bootstrap distributions of the parameters ({}). Also figures/{stem}.svg.",
                r.label
            ),
            svg,
        ));
    }
    Ok(figs)
}

/// The time series of trial `j` of a condition (`None` under two samples).
fn series_of(r: &ConditionResult, j: usize) -> Option<Series> {
    let t = &r.trials[j];
    if t.samples.len() < 2 {
        return None;
    }
    let fitted: Vec<usize> = t
        .samples
        .iter()
        .enumerate()
        .filter(|(_, s)| s.fit_weight > 0.0)
        .map(|(i, _)| i)
        .collect();
    let span = |i: Option<&usize>| i.map_or(0.0, |&i| i as f64 * t.dt_s);
    Some(Series {
        title: format!("{} ({}), {}", t.name, t.motion.label(), r.label),
        time_s: (0..t.samples.len()).map(|i| i as f64 * t.dt_s).collect(),
        x_m: t.samples.iter().map(|s| s.x_m).collect(),
        xd_m_s: t.samples.iter().map(|s| s.xd_m_s).collect(),
        zmp_m: t.samples.iter().map(|s| s.zmp_m).collect(),
        zmp_limits_m: (r.fit.controller.zmp_min_m, r.fit.controller.zmp_max_m),
        reference_m: r.fit.trial_reference_m(j),
        modes: r.fit.labels[j].clone(),
        fitted_s: (span(fitted.first()), span(fitted.last())),
    })
}

fn pole(q: &PoleJson) -> String {
    let (re, im) = (q.re, q.im);
    if im.abs() > 1e-12 {
        format!("{re:.3}{im:+.3}i")
    } else {
        format!("{re:.3}")
    }
}

/// A condition label as a file name: the session's rule, under which no two conditions of a
/// session collide (Session::parse refuses them).
fn sanitize(s: &str) -> String {
    comzmp_io::session::condition_stem(s)
}

/// The current time as `YYYY-MM-DD HH:MM UTC` (days from the epoch to a civil date by Howard
/// Hinnant's algorithm; std has no calendar and a crate for one line of provenance is not worth it).
fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs()) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02} {:02}:{:02} UTC",
        rem / 3600,
        rem % 3600 / 60
    )
}

/// Quiet trials drawn in the report's sway section (all are in its table).
pub const SWAY_FIGURE_TRIALS: usize = 4;

/// The sway section of a session with quiet-standing trials (docs/sway.md): the table of the
/// standard measures of every quiet trial, and for the first [`SWAY_FIGURE_TRIALS`] the COP (and
/// COM) trajectory with the 95 % prediction ellipse, the medio-lateral COP, COM and extrapolated
/// COM over time, and the Welch spectra; `None` without quiet
/// trials. A trial that cannot be measured is listed with its reason.
pub fn sway_section(
    session: &Session,
    figures: &Path,
    inputs: &[&Path],
) -> Result<Option<Section>, ReportError> {
    use comzmp_core::sway::{SwayOptions, segment_samples, welch_psd};
    use comzmp_io::session::Motion;
    use comzmp_io::sway::{MarginSettings, session_sway};
    let mut quiet = session.clone();
    quiet.trials.retain(|t| matches!(t.motion, Motion::Quiet));
    if quiet.trials.is_empty() {
        return Ok(None);
    }
    let opts = SwayOptions::default();
    let trials = session_sway(&quiet, &opts, &MarginSettings::default());
    let mm = |v: f64| fnum(Some(1e3 * v), 2);
    let mut rows = Vec::new();
    let mut warnings = Vec::new();
    let mut figs = Vec::new();
    for t in &trials {
        let trial = &quiet.trials[t.trial];
        let (tr, r) = match &t.result {
            Ok(ok) => ok,
            Err(why) => {
                warnings.push(format!("{}: no sway measures: {why}", trial.file_text));
                continue;
            }
        };
        let m = &r.cop;
        rows.push(vec![
            trial.file_text.clone(),
            trial.condition.clone(),
            fnum(Some(m.duration_s), 1),
            mm(m.plane.path_length_m),
            mm(m.plane.mean_velocity_m_s),
            mm(m.ml.rms_m),
            mm(m.ap.rms_m),
            fnum(Some(1e6 * m.plane.ellipse95.area_m2), 1),
            fnum(Some(m.ml.spectrum.f95_hz), 2),
            fnum(Some(m.ap.spectrum.f95_hz), 2),
            match &r.com {
                Ok(c) => mm(c.measures.ml.rms_m),
                Err(_) => "-".into(),
            },
        ]);
        if figs.len() >= 3 * SWAY_FIGURE_TRIALS {
            continue;
        }
        // The trajectory about its mean, with the ellipse.
        let [x, y] = &r.cop_window_m;
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        let (mx, my) = (mean(x), mean(y));
        let path: Vec<Point> = x
            .iter()
            .zip(y)
            .map(|(a, b)| [1e3 * (a - mx), 1e3 * (b - my)])
            .collect();
        let e = m.plane.ellipse95;
        let (c, s) = (e.angle_rad.cos(), e.angle_rad.sin());
        let ellipse: Vec<Point> = (0..=180)
            .map(|k| {
                let th = 2.0 * std::f64::consts::PI * k as f64 / 180.0;
                let (u, v) = (e.semi_major_m * th.cos(), e.semi_minor_m * th.sin());
                [1e3 * (u * c - v * s), 1e3 * (u * s + v * c)]
            })
            .collect();
        let mut groups = vec![
            ("COP".to_string(), vec![path]),
            ("95 % prediction ellipse".to_string(), vec![ellipse]),
        ];
        if let Ok(com) = &r.com {
            let [cx, cy] = &com.window_m;
            groups.push((
                "COM (force integration)".to_string(),
                vec![
                    cx.iter()
                        .zip(cy)
                        .map(|(a, b)| [1e3 * (a - mx), 1e3 * (b - my)])
                        .collect(),
                ],
            ));
        }
        let stem = trial.output_stem.clone();
        let svg = lines_svg(
            &format!("{}: COP in the plane", trial.file_text),
            ("medio-lateral [mm]", "antero-posterior [mm]"),
            &groups,
            640,
            560,
        )?;
        write_atomic(
            &figures.join(format!("sway_{stem}.svg")),
            svg.as_bytes(),
            inputs,
        )?;
        figs.push((
            format!(
                "{}: the COP about its mean, the 95 % prediction ellipse ({} mm^2) and the COM; {}.",
                trial.file_text,
                fnum(Some(1e6 * e.area_m2), 1),
                tr.source
            ),
            svg,
        ));
        // The medio-lateral COP, COM and extrapolated COM over time (the margin of stability is
        // the extrapolated COM's distance to the support's edges).
        if let Ok(com) = &r.com {
            let time = |v: &[f64]| -> Vec<Point> {
                v.iter()
                    .enumerate()
                    .map(|(i, p)| [i as f64 / tr.rate_hz, 1e3 * (p - mx)])
                    .collect()
            };
            let mut groups = vec![
                ("COP".to_string(), vec![time(x)]),
                ("COM".to_string(), vec![time(&com.window_m[0])]),
            ];
            if let Some(xc) = &com.xcom_m {
                groups.push(("extrapolated COM".to_string(), vec![time(&xc[0])]));
            }
            let svg = lines_svg(
                &format!(
                    "{}: medio-lateral COP, COM and extrapolated COM",
                    trial.file_text
                ),
                ("time [s]", "medio-lateral, about the COP's mean [mm]"),
                &groups,
                900,
                360,
            )?;
            write_atomic(
                &figures.join(format!("xcom_{stem}.svg")),
                svg.as_bytes(),
                inputs,
            )?;
            figs.push((
                format!(
                    "{}: the extrapolated COM (Hof 2005: x + v / sqrt(g / l), l {}), whose distance to the support's edges is the margin of stability.",
                    trial.file_text,
                    match &com.com_height_m {
                        Ok(h) => format!("{} m", fnum(Some(*h), 3)),
                        Err(why) => format!("unknown: {why}"),
                    }
                ),
                svg,
            ));
        }
        let seg = segment_samples(opts.segment_s, tr.rate_hz, x.len());
        let spectrum = |v: &[f64]| -> Vec<Point> {
            let (f, p) = welch_psd(v, tr.rate_hz, seg);
            f.iter()
                .zip(&p)
                .filter(|(f, _)| **f > 0.0 && **f <= opts.spectrum_max_hz)
                .map(|(f, p)| [*f, 1e6 * p])
                .collect()
        };
        let svg = lines_svg(
            &format!("{}: COP power spectra (Welch)", trial.file_text),
            ("frequency [Hz]", "power density [mm^2/Hz]"),
            &[
                ("medio-lateral".to_string(), vec![spectrum(x)]),
                ("antero-posterior".to_string(), vec![spectrum(y)]),
            ],
            640,
            400,
        )?;
        write_atomic(
            &figures.join(format!("spectra_{stem}.svg")),
            svg.as_bytes(),
            inputs,
        )?;
        figs.push((
            format!(
                "{}: Welch spectra (periodic Hann, {} s segments, half overlap); F95 {} Hz medio-lateral, {} Hz antero-posterior.",
                trial.file_text,
                opts.segment_s,
                fnum(Some(m.ml.spectrum.f95_hz), 2),
                fnum(Some(m.ap.spectrum.f95_hz), 2)
            ),
            svg,
        ));
    }
    Ok(Some(Section {
        title: "Quiet standing: sway measures".into(),
        paragraphs: vec![format!(
            "The standard posturography measures of the {} quiet trial(s) (docs/sway.md): the COP low-passed at {} Hz, the 95 % prediction ellipse (chi-square, 2 degrees of freedom), Welch spectra up to {} Hz; the COM by force integration where the trial allows it. The margin of stability needs the support's edges, which a recording does not hold: comzmp sway --support-ml gives it.",
            quiet.trials.len(),
            opts.cutoff_hz,
            opts.spectrum_max_hz
        )],
        tables: vec![Table {
            caption: "Sway measures of the quiet trials (mm, mm/s, mm^2, Hz)".into(),
            header: [
                "Trial",
                "Condition",
                "Duration (s)",
                "Path length",
                "Mean velocity",
                "RMS ML",
                "RMS AP",
                "Ellipse area",
                "F95 ML",
                "F95 AP",
                "COM RMS ML",
            ]
            .map(String::from)
            .to_vec(),
            rows,
        }],
        figures: figs,
        warnings,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A session of one quiet text trial (an inverted pendulum's COP and ground reaction) and one
    /// that cannot be measured: the sway section has a row for the first and a warning for the
    /// second, its two figures written and inlined; a session without quiet trials has none.
    #[test]
    fn quiet_trials_get_a_sway_section() {
        let dir = tempfile::tempdir().expect("tmp");
        let (m, w2, fs) = (60.0, 9.8 / 0.88, 100.0);
        let mut text = String::from("time\tml[m]\tap[m]\tfml[N]\tfap[N]\tfz[N]\n");
        for i in 0..3000 {
            let t = i as f64 / fs;
            let om = 2.0 * std::f64::consts::PI * 0.4;
            let x = 0.004 * (om * t).sin();
            let xdd = -om * om * x;
            let y = 0.006 * (0.5 * om * t).cos();
            let ydd = -0.25 * om * om * y;
            text.push_str(&format!(
                "{t}\t{}\t{}\t{}\t{}\t{}\n",
                x - xdd / w2,
                y - ydd / w2,
                m * xdd,
                m * ydd,
                m * 9.8
            ));
        }
        std::fs::write(dir.path().join("q.txt"), text).expect("trial");
        std::fs::write(dir.path().join("short.txt"), "time\tml[m]\tap[m]\tfml[N]\tfap[N]\tfz[N]\n0\t0\t0\t0\t0\t600\n0.01\t0\t0\t0\t0\t600\n").expect("trial");
        let manifest = "[subject]\nmass_kg = 60\nheight_m = 1.6\n[text]\ncop = [\"ml\", \"ap\"]\nforce = [\"fml\", \"fap\", \"fz\"]\nforce_on = \"subject\"\n[[trial]]\nfile = \"q.txt\"\nmotion = \"quiet\"\n[[trial]]\nfile = \"short.txt\"\nmotion = \"quiet\"\n";
        let session = Session::parse(manifest, &dir.path().join("s.toml")).expect("session");
        let figures = dir.path().join("figures");
        std::fs::create_dir_all(&figures).expect("dir");
        let s = sway_section(&session, &figures, &[])
            .expect("section")
            .expect("quiet trials");
        assert_eq!(s.tables[0].rows.len(), 1);
        assert_eq!(s.tables[0].rows[0][0], "q.txt");
        assert_eq!(s.warnings.len(), 1, "{:?}", s.warnings);
        assert!(s.warnings[0].contains("short.txt"));
        assert_eq!(s.figures.len(), 3);
        assert!(
            s.figures[1].1.contains("extrapolated COM"),
            "the session's height gives it"
        );
        assert!(
            s.figures[0].1.contains("<svg") && s.figures[0].1.contains("95 % prediction ellipse")
        );
        for f in ["sway_q.svg", "xcom_q.svg", "spectra_q.svg"] {
            assert!(figures.join(f).exists(), "{f}");
        }
        // The pendulum's COM sways less than its COP: its RMS is in the last column.
        let rms: f64 = s.tables[0].rows[0][5].parse().expect("rms");
        let com: f64 = s.tables[0].rows[0][10].parse().expect("com rms");
        assert!(com < rms, "{com} {rms}");
        let mut none = session.clone();
        for t in &mut none.trials {
            t.motion = comzmp_io::session::Motion::A;
        }
        assert!(
            sway_section(&none, &figures, &[])
                .expect("section")
                .is_none()
        );
    }
}
