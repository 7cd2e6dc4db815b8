//! Writing a manifest: a [`Session`] as `session.toml` text that [`Session::parse`] reads back to the
//! same session (the round-trip test below), every string escaped by the TOML writer.

use super::*;
use comzmp_core::segments::Sex;
use comzmp_core::signal::Padding;
use std::fmt::Write as _;

/// A TOML string literal.
fn quoted(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

fn axis_text(a: Axis) -> String {
    let name = ["x", "y", "z"][a.index.min(2)];
    if a.sign < 0.0 {
        format!("-{name}")
    } else {
        name.to_string()
    }
}

impl Session {
    /// The manifest's text: every setting written out (defaults included), trials with their files
    /// as written, so that it reads back from the same folder to this session.
    pub fn to_toml(&self) -> String {
        let mut o = String::new();
        o.push_str("[subject]\n");
        if let Some(id) = &self.subject_id {
            let _ = writeln!(o, "id = {}", quoted(id));
        }
        let _ = writeln!(o, "mass_kg = {}", self.mass_kg);
        if let Some(h) = self.height_m {
            let _ = writeln!(o, "height_m = {h}");
        }
        if let Some(sex) = self.sex {
            let name = match sex {
                Sex::Male => "male",
                Sex::Female => "female",
            };
            let _ = writeln!(o, "sex = \"{name}\"");
        }
        let _ = writeln!(
            o,
            "\n[lab]\nlateral_axis = \"{}\"\nvertical_axis = \"{}\"",
            axis_text(self.lateral),
            axis_text(self.vertical)
        );
        o.push_str("\n[com]\n");
        match &self.com {
            ComSource::Point(name) => {
                let _ = writeln!(o, "source = \"point\"\npoint = {}", quoted(name));
            }
            ComSource::ForceIntegration => o.push_str("source = \"force-integration\"\n"),
            ComSource::Segments => o.push_str("source = \"segments\"\n"),
            ComSource::OpenSim {
                prefix,
                lateral,
                vertical,
            } => {
                let _ = writeln!(
                    o,
                    "source = \"opensim\"\npoint = {}\nfile_lateral_axis = \"{}\"\nfile_vertical_axis = \"{}\"",
                    quoted(prefix),
                    axis_text(*lateral),
                    axis_text(*vertical)
                );
            }
        }
        // Without foot plates (a session of text exports) there is no [plates] section.
        if !self.feet.is_empty() {
            let feet: Vec<String> = self.feet.iter().map(usize::to_string).collect();
            let _ = writeln!(o, "\n[plates]\nfeet = [{}]", feet.join(", "));
            if let Some(a) = self.assist {
                let _ = writeln!(o, "assist = {a}");
            }
            let _ = writeln!(o, "zero = \"{}\"", self.zero.label());
        }
        if let Some(t) = &self.text {
            o.push_str("\n[text]\n");
            let list = |v: &[String]| v.iter().map(|c| quoted(c)).collect::<Vec<_>>().join(", ");
            match t.layout.as_deref().and_then(TextColumns::of_layout) {
                Some(layout) => {
                    let _ = writeln!(
                        o,
                        "layout = {}",
                        quoted(layout.layout.as_deref().unwrap_or(""))
                    );
                    // The layout's own units are implied by it; only the manifest's are written.
                    let extra: Vec<&(String, String)> =
                        t.units.iter().skip(layout.units.len()).collect();
                    if !extra.is_empty() {
                        let u: Vec<String> = extra
                            .iter()
                            .map(|(c, u)| format!("{} = {}", quoted(c), quoted(u)))
                            .collect();
                        let _ = writeln!(o, "units = {{ {} }}", u.join(", "));
                    }
                }
                None => {
                    let _ = writeln!(
                        o,
                        "cop = [{}]\nforce = [{}]\nforce_on = \"{}\"",
                        list(&t.cop),
                        list(&t.force),
                        if t.force_on_subject {
                            "subject"
                        } else {
                            "plate"
                        }
                    );
                    if !t.units.is_empty() {
                        let u: Vec<String> = t
                            .units
                            .iter()
                            .map(|(c, u)| format!("{} = {}", quoted(c), quoted(u)))
                            .collect();
                        let _ = writeln!(o, "units = {{ {} }}", u.join(", "));
                    }
                }
            }
        }
        let padding = match self.padding {
            Padding::Scipy => "scipy",
            // The only padding in seconds a manifest can give.
            Padding::Seconds(_) => "odd-1s",
        };
        let _ = writeln!(
            o,
            "\n[filter]\norder = {}\ncutoff_hz = {}\npadding = \"{padding}\"",
            self.filter_order, self.cutoff_hz
        );
        let _ = writeln!(
            o,
            "\n[events]\nvalid_start = {}",
            quoted(&self.valid_start_event.label)
        );
        if let Some(c) = &self.valid_start_event.context {
            let _ = writeln!(o, "valid_start_context = {}", quoted(c));
        }
        for t in &self.trials {
            let _ = writeln!(
                o,
                "\n[[trial]]\nfile = {}\nmotion = \"{}\"\ncondition = {}",
                quoted(&t.file_text),
                t.motion.label(),
                quoted(&t.condition)
            );
            if let Some(c) = &t.com_file_text {
                let _ = writeln!(o, "com_file = {}", quoted(c));
            }
        }
        o
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Everything of a session but the lines, which depend on the layout of the text.
    fn without_lines(s: &Session) -> Session {
        let mut s = s.clone();
        for t in &mut s.trials {
            t.line = 0;
        }
        s
    }

    #[test]
    fn a_written_manifest_reads_back_to_the_same_session() {
        let dir = Path::new("/data/lab");
        let text = r#"
[subject]
id = "S01 \"left\""
mass_kg = 61.5
height_m = 1.70
sex = "female"
[lab]
lateral_axis = "-y"
vertical_axis = "z"
[com]
source = "opensim"
point = "center_of_mass"
file_lateral_axis = "-z"
file_vertical_axis = "y"
[plates]
feet = [2, 1]
assist = 3
zero = "never"
[filter]
order = 4
cutoff_hz = 2.5
padding = "scipy"
[events]
valid_start = "Start \"valid\""
valid_start_context = "General"
[[trial]]
file = "s1/trial 1.c3d"
motion = "d"
condition = "eyes closed"
com_file = "s1/trial 1_com.sto"
[[trial]]
file = "s2/trial.c3d"
motion = "push"
com_file = "s2/com.sto"
"#;
        let a = Session::parse(text, &dir.join("session.toml")).expect("manifest");
        let written = a.to_toml();
        let b = Session::parse(&written, &dir.join("session.toml")).expect("written manifest");
        assert_eq!(without_lines(&a), without_lines(&b), "{written}");
        // And once more: the text is a fixed point.
        assert_eq!(b.to_toml(), written);
        // The simplest manifest, with its defaults written out.
        let c = Session::parse(
            "[subject]\nmass_kg = 70\n[plates]\nfeet = [1, 2]\n[[trial]]\nfile = \"t.c3d\"\nmotion = \"a\"\n",
            &dir.join("s.toml"),
        )
        .expect("manifest");
        let d = Session::parse(&c.to_toml(), &dir.join("s.toml")).expect("written");
        assert_eq!(without_lines(&c), without_lines(&d));
    }

    /// Sessions of force-plate text exports, by a layout and by named columns, read back the same;
    /// a text trial without [text], a C3D trial without [plates], and both column styles at once
    /// are refused with the fix.
    #[test]
    fn text_sessions_read_back_and_bad_ones_say_why() {
        let dir = Path::new("/data/lab");
        for text_section in [
            "[text]\nlayout = \"bds\"\n",
            "[text]\nlayout = \"pds\"\nunits = { COPNET_X = \"mm\" }\n",
            "[text]\ncop = [\"CoPy\", \"CoPx\"]\nforce = [\"Fy\", \"Fx\", \"Fz\"]\nforce_on = \"plate\"\nunits = { CoPx = \"mm\", CoPy = \"mm\" }\n",
        ] {
            let text = format!(
                "[subject]\nmass_kg = 60\nheight_m = 1.6\n{text_section}[[trial]]\nfile = \"q.txt\"\nmotion = \"quiet\"\n"
            );
            let a = Session::parse(&text, &dir.join("s.toml")).expect("text session");
            assert!(a.text.is_some() && a.feet.is_empty());
            let b = Session::parse(&a.to_toml(), &dir.join("s.toml")).expect("written");
            assert_eq!(without_lines(&a), without_lines(&b), "{}", a.to_toml());
        }
        let bad = |text: &str, needle: &str| {
            let e = Session::parse(text, &dir.join("s.toml"))
                .expect_err(needle)
                .to_string();
            assert!(e.contains(needle), "{e}");
        };
        let trial = "[[trial]]\nfile = \"q.txt\"\nmotion = \"quiet\"\n";
        bad(
            &format!("[subject]\nmass_kg = 60\nheight_m = 1.6\n{trial}"),
            "needs a [text] section",
        );
        bad(
            "[subject]\nmass_kg = 60\n[[trial]]\nfile = \"t.c3d\"\nmotion = \"a\"\n",
            "name their foot plates",
        );
        bad(
            &format!(
                "[subject]\nmass_kg = 60\nheight_m = 1.6\n[text]\nlayout = \"bds\"\ncop = [\"a\", \"b\"]\n{trial}"
            ),
            "not both",
        );
        bad(
            &format!("[subject]\nmass_kg = 60\n[text]\nlayout = \"bds\"\n{trial}"),
            "add height_m",
        );
        bad(
            &format!(
                "[subject]\nmass_kg = 60\nheight_m = 1.6\n[text]\ncop = [\"a\", \"b\"]\nforce = [\"f\", \"g\", \"h\"]\n{trial}"
            ),
            "force_on",
        );
    }
}
