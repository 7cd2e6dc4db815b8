//! Manifests from a public data set's own metadata (`comzmp import`).
//!
//! BDS (Santos and Duarte 2016): `BDSinfo.txt` is a tab-separated table with a row per trial
//! (`Trial`, `Subject`, `Vision`, `Surface`, ..., `Height` in cm, `Weight` in kg, ...). Each subject
//! gets one manifest: `[subject]` with its id, mass and height, `[text] layout = "bds"`, and one
//! quiet-standing `[[trial]]` per trial whose file (`<Trial>.txt`) is in the data folder, its
//! condition the trial's vision and surface (`open-firm`, `closed-foam`, ...). Trials whose files
//! are not there are counted, not listed (the data set is 1,930 files; a lab may hold a part).

use crate::session::Session;
use std::path::{Path, PathBuf};

/// One subject's manifest.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportedSubject {
    /// The subject's id (`BDS subject N`).
    pub id: String,
    /// The manifest's file name within the output folder (`bds-subject-NNN/session.toml`).
    pub path: PathBuf,
    /// Its text (read back by [`Session::parse`] before it is returned).
    pub manifest: String,
    /// Trials listed.
    pub trials: usize,
    /// Trials of the metadata whose files are not in the data folder.
    pub missing: usize,
}

/// Why the metadata cannot be imported; each names the file and the fix.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}: {problem}")]
pub struct ImportError {
    /// The metadata file.
    pub file: String,
    /// What is wrong.
    pub problem: String,
}

/// The manifests of the BDS metadata `info_text` (the file `info_name`), with the trial files in
/// `data_dir` (written as absolute paths: the manifests may live anywhere). Subjects in order of
/// their number; subjects none of whose trials are in `data_dir` get no manifest.
pub fn bds_manifests(
    info_text: &str,
    info_name: &str,
    data_dir: &Path,
) -> Result<Vec<ImportedSubject>, ImportError> {
    let fail = |problem: String| ImportError {
        file: info_name.to_string(),
        problem,
    };
    let mut lines = info_text.lines();
    let header: Vec<&str> = lines
        .next()
        .ok_or_else(|| fail("empty: not the BDS metadata (BDSinfo.txt)".into()))?
        .split('\t')
        .map(str::trim)
        .collect();
    let col = |name: &str| {
        header.iter().position(|h| *h == name).ok_or_else(|| {
            fail(format!(
                "no column {name:?}: not the BDS metadata (BDSinfo.txt has Trial, Subject, Vision, Surface, Height, Weight)"
            ))
        })
    };
    let (trial, subject, vision, surface, height, weight) = (
        col("Trial")?,
        col("Subject")?,
        col("Vision")?,
        col("Surface")?,
        col("Height")?,
        col("Weight")?,
    );
    let data_dir = data_dir.canonicalize().map_err(|e| {
        fail(format!(
            "{}: the data folder cannot be read: {e}",
            data_dir.display()
        ))
    })?;
    // Per subject: its mass, height, trials found (file, condition) and trials missing.
    type Found = (f64, f64, Vec<(String, String)>, usize);
    let mut subjects: std::collections::BTreeMap<u32, Found> = Default::default();
    for (k, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split('\t').map(str::trim).collect();
        let get = |i: usize| f.get(i).copied().unwrap_or("");
        let row = k + 2;
        let number = |i: usize, what: &str| -> Result<f64, ImportError> {
            get(i)
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && *v > 0.0)
                .ok_or_else(|| {
                    fail(format!(
                        "line {row}: {what} {:?} is not a positive number",
                        get(i)
                    ))
                })
        };
        let id: u32 = get(subject).parse().map_err(|_| {
            fail(format!(
                "line {row}: Subject {:?} is not a number",
                get(subject)
            ))
        })?;
        let (mass, h_cm) = (
            number(weight, "Weight (kg)")?,
            number(height, "Height (cm)")?,
        );
        let name = get(trial);
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric()) {
            return Err(fail(format!(
                "line {row}: Trial {name:?} is not a trial name such as BDS00001"
            )));
        }
        let condition = format!("{}-{}", get(vision), get(surface)).to_lowercase();
        let e = subjects
            .entry(id)
            .or_insert((mass, h_cm / 100.0, Vec::new(), 0));
        let file = data_dir.join(format!("{name}.txt"));
        if file.is_file() {
            e.2.push((file.display().to_string(), condition));
        } else {
            e.3 += 1;
        }
    }
    let quoted = |s: &str| toml::Value::String(s.to_string()).to_string();
    let mut out = Vec::new();
    for (id, (mass, height, trials, missing)) in subjects {
        if trials.is_empty() {
            continue;
        }
        let name = format!("BDS subject {id}");
        let mut m = format!(
            "# From {info_name} (Santos and Duarte 2016, PeerJ 4:e2648) by comzmp import bds\n\n[subject]\nid = {}\nmass_kg = {mass}\nheight_m = {height}\n\n[text]\nlayout = \"bds\"\n",
            quoted(&name)
        );
        for (file, condition) in &trials {
            m.push_str(&format!(
                "\n[[trial]]\nfile = {}\nmotion = \"quiet\"\ncondition = {}\n",
                quoted(file),
                quoted(condition)
            ));
        }
        let path = PathBuf::from(format!("bds-subject-{id:03}")).join("session.toml");
        Session::parse(&m, &path).map_err(|e| {
            fail(format!(
                "the manifest of subject {id} does not read back: {e}"
            ))
        })?;
        out.push(ImportedSubject {
            id: name,
            path,
            manifest: m,
            trials: trials.len(),
            missing,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    const INFO: &str = "Trial\tSubject\tVision\tSurface\tAge\tHeight\tWeight\n\
        BDS00001\t1\tOpen\tFirm\t33\t157.5\t54.2\n\
        BDS00002\t1\tClosed\tFoam\t33\t157.5\t54.2\n\
        BDS00003\t2\tOpen\tFirm\t70\t170\t80\n\
        BDS00004\t3\tOpen\tFoam\t50\t180\t90\n";

    /// Subjects with trial files get a manifest (mass, height in m, a trial per file present, its
    /// vision and surface as condition); the others none; missing files are counted.
    #[test]
    fn bds_metadata_gives_a_manifest_per_subject_with_files() {
        let dir = tempfile::tempdir().expect("tmp");
        for t in ["BDS00001", "BDS00004"] {
            std::fs::write(dir.path().join(format!("{t}.txt")), "x").expect("file");
        }
        let s = bds_manifests(INFO, "BDSinfo.txt", dir.path()).expect("import");
        assert_eq!(s.len(), 2);
        assert_eq!(
            (s[0].id.as_str(), s[0].trials, s[0].missing),
            ("BDS subject 1", 1, 1)
        );
        assert_eq!(
            (s[1].id.as_str(), s[1].trials, s[1].missing),
            ("BDS subject 3", 1, 0)
        );
        let m = Session::parse(&s[1].manifest, &s[1].path).expect("manifest");
        assert_eq!(m.subject_id.as_deref(), Some("BDS subject 3"));
        assert!(
            (m.mass_kg - 90.0).abs() < 1e-12 && (m.height_m.unwrap_or(0.0) - 1.8).abs() < 1e-12
        );
        assert_eq!(m.trials[0].condition, "open-foam");
        assert_eq!(s[1].path, PathBuf::from("bds-subject-003/session.toml"));
    }

    #[test]
    fn bad_metadata_is_named() {
        let dir = tempfile::tempdir().expect("tmp");
        let e = bds_manifests("Trial\tSubject\n", "info.txt", dir.path()).expect_err("no columns");
        assert!(e.to_string().contains("no column \"Vision\""), "{e}");
        let bad = INFO.replace("54.2", "heavy");
        let e = bds_manifests(&bad, "info.txt", dir.path()).expect_err("bad weight");
        assert!(e.to_string().contains("line 2: Weight (kg)"), "{e}");
    }
}
