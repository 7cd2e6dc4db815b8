//! What the page and the hub say to each other: the stable region as the page draws it, and the
//! commands a page sends (the messages themselves: [`super::wire`]).

use super::*;

/// The stable region of `cl` as the page draws it: per row of the phase-plane view (`rows` values
/// of $\dot x$ across `view`), the stable $x$ intervals, exact by [`StableRegion::row_intervals`].
pub fn region_drawing(cl: &ClosedLoop, view: PhaseBox, rows: usize, source: &str) -> RegionDrawing {
    let d = default_box(cl);
    let domain = PhaseBox {
        x: (d.x.0.min(view.x.0), d.x.1.max(view.x.1)),
        xd: (d.xd.0.min(view.xd.0), d.xd.1.max(view.xd.1)),
    };
    let controller = ControllerParams::of(cl);
    match StableRegion::new(cl, domain) {
        Ok(r) => {
            let rows = rows.max(1);
            let mut out = Vec::new();
            let dy = (view.xd.1 - view.xd.0) / rows as f64;
            let rows = (0..rows)
                .map(|i| {
                    let y = view.xd.0 + (i as f64 + 0.5) * dy;
                    out.clear();
                    r.row_intervals(y, view.x, &mut out);
                    (y, out.iter().map(|(a, b)| [*a, *b]).collect())
                })
                .collect();
            RegionDrawing::Drawn {
                source: source.to_string(),
                kind: r.kind().label(),
                controller,
                view: ViewBox {
                    x: [view.x.0, view.x.1],
                    xd: [view.xd.0, view.xd.1],
                },
                row_height_m_s: dy,
                rows,
            }
        }
        Err(e) => RegionDrawing::Failed {
            source: source.to_string(),
            controller,
            error: e.to_string(),
        },
    }
}

/// A command from a display client (JSON text, `{"cmd": ...}`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(tag = "cmd", rename_all = "snake_case", deny_unknown_fields)]
pub enum Command {
    /// Show a new reference position (m).
    SetReference {
        /// Lateral position (m).
        x_m: f64,
    },
    /// Show a new COM-height reference (m); `null` hides it.
    SetHeightReference {
        /// Height (m).
        z_m: Option<f64>,
    },
    /// Push the simulated subject (`sim` only): `direction` +1 or -1 along the lateral axis.
    Push {
        /// Sign of the push.
        direction: f64,
    },
    /// Start a trial.
    TrialStart,
    /// Mark the valid start of the running trial now.
    MarkValidStart,
    /// Stop the running trial.
    TrialStop,
    /// Start the controller estimate afresh.
    ResetEstimate,
}

/// Parse a client message; the error says what was wrong (it is counted, not answered).
pub fn parse_command(text: &str) -> Result<Command, String> {
    if text.len() > 4096 {
        return Err(format!("{} bytes: too long for a command", text.len()));
    }
    let c: Command = serde_json::from_str(text).map_err(|e| e.to_string())?;
    let finite = match c {
        Command::SetReference { x_m } => x_m.is_finite() && x_m.abs() < 10.0,
        Command::SetHeightReference { z_m } => {
            z_m.is_none_or(|z| z.is_finite() && z > 0.2 && z < 3.0)
        }
        Command::Push { direction } => direction.is_finite() && direction != 0.0,
        _ => true,
    };
    if finite {
        Ok(c)
    } else {
        Err("value out of range".into())
    }
}
