//! The feedback delay's checks: what the lag scan says about the delay and so about the gains
//! (docs/identification.md, "The feedback delay").

use super::{Param, Status, Warning};
use crate::identify::{Diagnostics, Fit};

/// What the lag scan says about the delay and so about the gains (docs/identification.md, "The
/// feedback delay").
pub(super) fn delay_checks(
    fit: &Fit,
    d: &Diagnostics,
    estimates_delay: bool,
    w: &mut Vec<Warning>,
) {
    let Some(ev) = fit.delay_evidence.or(d.delay_evidence) else {
        return;
    };
    let max_lag = d.lag_scan.last().map_or(super::LAG_SCAN_MAX_S, |l| l.0);
    let gains = [Param::K1, Param::K2];
    if ev.determined() {
        if estimates_delay {
            if (fit.delay_s - ev.lag_s).abs() > 0.03 {
                w.push(Warning::new(
                    "delay_inconsistent",
                    &[Param::Delay, Param::K1, Param::K2],
                    Status::PoorlyDetermined,
                    format!(
                        "the fitted delay {:.3} s differs from the lag scan's sharp minimum at {:.3} s",
                        fit.delay_s, ev.lag_s
                    ),
                ));
            }
        } else if ev.lag_s > 0.02 {
            w.push(Warning::new(
                "feedback_delay",
                &gains,
                Status::Effective,
                format!(
                    "the ZMP follows the state about {:.3} s late (lag scan: RMS ZMP residual {:.2} mm there, {:.2} mm without lag): k1 and k2 are the no-delay equivalent of a delayed feedback; --method robust fits the delay",
                    ev.lag_s,
                    1e3 * ev.rms_at_lag_m,
                    1e3 * ev.rms_no_lag_m
                ),
            ));
        }
        return;
    }
    let why = if ev.at_bound {
        format!("the lag scan's minimum sits on its bound {max_lag:.2} s (the delay may be longer)")
    } else {
        let agreement = if ev.trials_t != 0.0 {
            format!(
                "and the push-back trials agree on it only to a paired t of {:.1}, under {:.1}",
                ev.trials_t,
                super::EXCLUDE_T
            )
        } else {
            "and there are not 3 push-back trials to agree on one".to_string()
        };
        format!(
            "the ZMP residual of the linear mode changes by under {:.0} % over lags of 0 to {max_lag:.2} s (smallest rise {:.0} %, {agreement}): these loci do not fix a feedback delay",
            100.0 * super::SHARP_MINIMUM,
            100.0 * ev.sharpness,
        )
    };
    // The reference is not among them: at the equilibrium the ZMP equals the reference whatever
    // the delay, and the no-delay fit's intercept and gains keep that equilibrium.
    w.push(Warning::new(
        "delay_undetermined",
        &[Param::K1, Param::K2],
        Status::Effective,
        format!(
            "{why}; k1 and k2 are the no-delay equivalent, the subject's own gains only if there is no delay (push-back trials fix the delay)"
        ),
    ));
    if estimates_delay {
        w.push(Warning::new(
            if ev.at_bound {
                "delay_at_bound"
            } else {
                "delay_undetermined"
            },
            &[Param::Delay],
            if fit.delay_s > 0.0 {
                Status::PoorlyDetermined
            } else {
                Status::NotIdentifiable
            },
            format!("{why}; the delay given was chosen by the simulated-trajectory error alone"),
        ));
    }
}
