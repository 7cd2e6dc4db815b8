//! A plate's signals: the `FORCE_PLATFORM:ZERO` baseline, force, moment, COP and free moment
//! in the lab frame, and its loads alone (whole, or along one axis), the net COP's inputs
//! (`net.rs`).

use super::*;

/// Whether to subtract the `FORCE_PLATFORM:ZERO` baseline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ZeroPolicy {
    /// As [`ZeroPolicy::AsSpecified`], except where the plate carries a load during the baseline
    /// frames (a mean vertical force of [`LOADED_ZERO_N`] or more): then the baseline would
    /// subtract the subject, and it is skipped (see [`Baseline::SkippedLoaded`]). An amplifier
    /// offset (tens of newtons on the files here) is still removed.
    #[default]
    Auto,
    /// As the C3D specification says: subtract the mean over frames `ZERO[0]..=ZERO[1]` when that is
    /// a valid range (`1 <= first <= last`); `0` or `last < first` means no baseline.
    AsSpecified,
    /// Never subtract a baseline.
    Never,
}

impl ZeroPolicy {
    /// Every policy.
    pub const ALL: [ZeroPolicy; 3] = [ZeroPolicy::Auto, ZeroPolicy::AsSpecified, ZeroPolicy::Never];
    /// The name in manifests and on the command line: `auto`, `as-specified`, `never`.
    pub fn label(self) -> &'static str {
        match self {
            ZeroPolicy::Auto => "auto",
            ZeroPolicy::AsSpecified => "as-specified",
            ZeroPolicy::Never => "never",
        }
    }
    /// The policy named `label` ([`ZeroPolicy::label`]), if there is one.
    pub fn from_label(label: &str) -> Option<ZeroPolicy> {
        Self::ALL.into_iter().find(|z| z.label() == label.trim())
    }
}

/// A mean vertical force over the `ZERO` frames at or above this (N) is a load, not an amplifier
/// offset: a standing adult puts 150 N or more on a plate, the offsets of the files in
/// `../shared/data` are 8 to 46 N.
pub const LOADED_ZERO_N: f64 = 100.0;

/// What became of a plate's `FORCE_PLATFORM:ZERO` baseline.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Baseline {
    /// No baseline applies (none in the file, an empty range, or [`ZeroPolicy::Never`]).
    #[default]
    None,
    /// The mean over the window was subtracted.
    Subtracted,
    /// The window carries a load (its mean vertical force, N): not subtracted
    /// ([`ZeroPolicy::Auto`]).
    SkippedLoaded {
        /// Mean vertical force over the window (N, magnitude).
        window_fz_n: f64,
    },
}

impl Baseline {
    /// The note for a skipped baseline of plate `plate` (`override_with` names the setting that
    /// subtracts it anyway); `None` for the others.
    pub fn skipped_note(&self, plate: usize, override_with: &str) -> Option<String> {
        match self {
            Baseline::SkippedLoaded { window_fz_n } => Some(format!(
                "plate {plate}: the FORCE_PLATFORM:ZERO frames carry {window_fz_n:.0} N (the subject stood on the plate): that baseline is not subtracted ({override_with} subtracts it anyway)"
            )),
            _ => None,
        }
    }
}

/// Options of the plate computations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlateOptions {
    /// Vertical load (N) below which a plate's COP is undefined (NaN).
    pub min_fz_n: f64,
    /// Baseline handling.
    pub zero: ZeroPolicy,
}

impl Default for PlateOptions {
    fn default() -> Self {
        Self {
            min_fz_n: 20.0,
            zero: ZeroPolicy::Auto,
        }
    }
}

/// The analog sample range (half-open) of the `ZERO` baseline window, if one applies.
pub fn zero_window(c3d: &C3d, policy: ZeroPolicy) -> Option<(usize, usize)> {
    if policy == ZeroPolicy::Never {
        return None;
    }
    let z = c3d.parameters.ints("FORCE_PLATFORM", "ZERO")?;
    let (first, last) = (*z.first()?, *z.get(1)?);
    if first < 1 || last < first {
        return None;
    }
    let spf = c3d.analog.samples_per_frame.max(1);
    let n = c3d.analog.n_samples();
    let a = ((first as usize - 1) * spf).min(n);
    let b = (last as usize * spf).min(n);
    (b > a).then_some((a, b))
}

/// Compute the signals of one plate; COP is NaN where `|Fz| < min_fz_n`.
pub fn plate_signals(c3d: &C3d, info: &PlateInfo, opts: &PlateOptions) -> PlateSignals {
    let n = c3d.analog.n_samples();
    let mut full = FullOutputs {
        moment_n_m: Vec::with_capacity(n),
        cop_m: Vec::with_capacity(n),
        free_moment_n_m: Vec::with_capacity(n),
    };
    let mut loads = PlateLoads::with_capacity(info, n);
    let mut sink = WithFull {
        loads: &mut loads,
        full: &mut full,
    };
    (loads.sign, loads.baseline) = loads_into(c3d, info, opts, &mut sink);
    PlateSignals {
        force_n: loads.force_n,
        moment_n_m: full.moment_n_m,
        cop_m: full.cop_m,
        free_moment_n_m: full.free_moment_n_m,
        load_moment_n_m: loads.load_moment_n_m,
        centre_m: loads.centre_m,
        vertical_axis: loads.vertical_axis,
        sign: loads.sign,
        baseline: loads.baseline,
    }
}

/// The loads of one plate ([`PlateLoads`]: its force and load moment, equal to
/// [`plate_signals`]'s to the bit), without its COP, moment and free moment: what the net COP of
/// the feet and the assist force need, at about half the cost.
pub fn plate_loads(c3d: &C3d, info: &PlateInfo, opts: &PlateOptions) -> PlateLoads {
    let mut out = PlateLoads::with_capacity(info, 0);
    plate_loads_into(c3d, info, opts, &mut out);
    out
}

/// [`plate_loads`] into `out`, reusing the memory of its buffers (as [`read_c3d_into`] does:
/// for a pipeline that computes trial after trial).
///
/// [`read_c3d_into`]: crate::c3d::read_c3d_into
pub fn plate_loads_into(c3d: &C3d, info: &PlateInfo, opts: &PlateOptions, out: &mut PlateLoads) {
    let n = c3d.analog.n_samples();
    *out = PlateLoads {
        force_n: crate::emptied(&mut out.force_n, n),
        load_moment_n_m: crate::emptied(&mut out.load_moment_n_m, n),
        ..PlateLoads::with_capacity(info, 0)
    };
    (out.sign, out.baseline) = loads_into(c3d, info, opts, out);
}

/// One sample of [`PlateAxisLoads`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AxisLoad {
    /// The vertical reaction (N, positive up when loaded): [`PlateLoads::vertical_n`].
    pub vertical_n: f64,
    /// The reaction along the axis (N, lab frame).
    pub force_along_n: f64,
    /// $F_v (p - c)$ along the axis (N m, lab frame).
    pub load_moment_along_n_m: f64,
}

/// One plate's loads along one lab axis (analog rate): per sample its vertical reaction, its
/// force and load moment along `axis` ([`PlateLoads`]'s components, to the bit), what the ZMP
/// along the lateral axis and the lateral forces need, in half the memory.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlateAxisLoads {
    /// A sample per analog sample.
    pub samples: Vec<AxisLoad>,
    /// The lab axis (0 = x, 1 = y, 2 = z).
    pub axis: usize,
    /// Surface centre (m, lab frame).
    pub centre_m: [f64; 3],
    /// The lab's vertical axis for this plate ([`PlateInfo::vertical_axis`]).
    pub vertical_axis: usize,
    /// +1 when the file stores the reaction, -1 when it stores the action on the plate.
    pub sign: f64,
    /// What became of the `FORCE_PLATFORM:ZERO` baseline.
    pub baseline: Baseline,
}

/// [`plate_loads`] along lab axis `axis` only ([`PlateAxisLoads`]); `axis` must be 0, 1 or 2
/// (a larger one panics on the first sample).
pub fn plate_loads_along(
    c3d: &C3d,
    info: &PlateInfo,
    opts: &PlateOptions,
    axis: usize,
) -> PlateAxisLoads {
    let mut out = PlateAxisLoads::default();
    plate_loads_along_into(c3d, info, opts, axis, &mut out);
    out
}

/// [`plate_loads_along`] into `out`, reusing the memory of its buffer (as [`plate_loads_into`]).
pub fn plate_loads_along_into(
    c3d: &C3d,
    info: &PlateInfo,
    opts: &PlateOptions,
    axis: usize,
    out: &mut PlateAxisLoads,
) {
    *out = PlateAxisLoads {
        samples: crate::emptied(&mut out.samples, c3d.analog.n_samples()),
        axis,
        centre_m: info.centre_m,
        vertical_axis: info.vertical_axis,
        sign: 1.0,
        baseline: Baseline::None,
    };
    (out.sign, out.baseline) = loads_into(c3d, info, opts, out);
}

/// Samples a block of [`SamplePass::blocks`] (its columns on the stack, 14 to 19 kB).
const LOAD_BLOCK: usize = 128;

/// A block's channel columns (up to eight: TYPE 3).
type Inputs = [[f64; LOAD_BLOCK]; 8];

/// Where a plate pass puts each sample: [`PlateLoads`] keeps the lab-frame reaction and load
/// moment, [`WithFull`] those and the rest of [`plate_signals`], [`PlateAxisLoads`] their
/// components along its axis (each computes only what it keeps).
trait LoadSink {
    /// Append one sample per item of `wrenches` (the plate-frame force and moment about the
    /// surface centre, N and N m, with the upward sign; a map over the analog rows, of known
    /// length); returns the lab vertical reaction of largest magnitude. TYPE 1 plates.
    fn extend_wrenches(
        &mut self,
        pass: &SamplePass<'_>,
        wrenches: impl Iterator<Item = ([f64; 3], [f64; 3])>,
    ) -> f64;

    /// Negate every sample (the file stores the action on the plate).
    fn flip(&mut self);
}

/// A [`LoadSink`] fed from a plate's [`LinearLoads`] (calibrated plates), with the `M` outputs
/// of the whole loads it keeps.
trait LinearSink<const M: usize>: LoadSink {
    /// The outputs of the whole loads kept (force x, y, z, load moment x, y, z: 0 to 5).
    fn kept(&self) -> [usize; M];
    /// Append one sample per item of `outputs` (its analog row and the kept outputs, upward
    /// sign); returns the lab vertical reaction of largest magnitude.
    fn take<'r>(
        &mut self,
        pass: &SamplePass<'_>,
        outputs: impl Iterator<Item = (&'r [f64], [f64; M])>,
    ) -> f64;
    /// Append one sample per analog row of `values` (`nch` values a row) and return the peak,
    /// where this sink has a pass by columns for `pass`'s plate, by its matrix `map` where it has
    /// one ([`PlateLoads`]: [`SamplePass::blocks`]); `None`, and nothing appended, elsewhere.
    fn take_by_columns(
        &mut self,
        _: &SamplePass<'_>,
        _: Option<&LinearLoads>,
        _: &[f64],
        _: usize,
    ) -> Option<f64> {
        None
    }
}

/// The largest magnitude so far, kept with its sign.
#[inline(always)]
fn keep_peak(peak: &mut f64, v: f64) {
    if v.abs() > peak.abs() {
        *peak = v;
    }
}

/// [`keep_peak`] of each of `values` in turn, the same value to the bit: their largest magnitude
/// (a reduction the compiler takes several values at a time; `max` passes over NaN, as the
/// comparison does), then the first value of that magnitude where it beats the peak's.
#[inline(always)]
fn keep_peak_of(peak: &mut f64, values: &[f64]) {
    let largest = values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if largest > peak.abs()
        && let Some(&v) = values
            .iter()
            .find(|v| v.abs().to_bits() == largest.to_bits())
    {
        *peak = v;
    }
}

/// A plate's lab-frame reaction and load moment from its plate-frame wrench `(f, m)`:
/// Fv_lab (p - c)_lab = sign fv_lab R (-m_y, m_x, 0) / f_z, with fv_lab / f_z = `R[v][2]` for a
/// horizontal plate.
#[inline(always)]
fn lab_loads(info: &PlateInfo, f: [f64; 3], m: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let r = &info.lab_from_plate;
    let k = r[info.vertical_axis][2];
    let lm = rotate(r, [-m[1], m[0], 0.0]);
    (rotate(r, f), [k * lm[0], k * lm[1], k * lm[2]])
}

impl LoadSink for PlateLoads {
    #[inline(always)]
    fn extend_wrenches(
        &mut self,
        pass: &SamplePass<'_>,
        wrenches: impl Iterator<Item = ([f64; 3], [f64; 3])>,
    ) -> f64 {
        let mut peak = 0.0;
        for (f, m) in wrenches {
            self.push_wrench(pass.info, f, m, &mut peak);
        }
        peak
    }
    fn flip(&mut self) {
        self.force_n.iter_mut().for_each(negate);
        self.load_moment_n_m.iter_mut().for_each(negate);
    }
}

impl LinearSink<6> for PlateLoads {
    fn kept(&self) -> [usize; 6] {
        [0, 1, 2, 3, 4, 5]
    }
    #[inline(always)]
    fn take<'r>(
        &mut self,
        _: &SamplePass<'_>,
        outputs: impl Iterator<Item = (&'r [f64], [f64; 6])>,
    ) -> f64 {
        let mut peak = 0.0;
        for (_, loads) in outputs {
            self.push_loads(loads, &mut peak);
        }
        peak
    }
    #[inline(always)]
    fn take_by_columns(
        &mut self,
        pass: &SamplePass<'_>,
        map: Option<&LinearLoads>,
        values: &[f64],
        nch: usize,
    ) -> Option<f64> {
        let (forces, moments) = (&mut self.force_n, &mut self.load_moment_n_m);
        let all = [0, 1, 2, 3, 4, 5];
        pass.by_columns(map).then(|| {
            pass.blocks(map, values, nch, all, self.vertical_axis, |y, len| {
                let [f0, f1, f2, l0, l1, l2] = y.each_ref().map(|c| &c[..len]);
                forces.extend((0..len).map(|i| [f0[i], f1[i], f2[i]]));
                moments.extend((0..len).map(|i| [l0[i], l1[i], l2[i]]));
            })
        })
    }
}

fn negate(v: &mut [f64; 3]) {
    *v = [-v[0], -v[1], -v[2]];
}

/// [`PlateLoads`] and the rest of [`plate_signals`].
struct WithFull<'a> {
    loads: &'a mut PlateLoads,
    full: &'a mut FullOutputs,
}

impl LoadSink for WithFull<'_> {
    #[inline(always)]
    fn extend_wrenches(
        &mut self,
        pass: &SamplePass<'_>,
        wrenches: impl Iterator<Item = ([f64; 3], [f64; 3])>,
    ) -> f64 {
        let mut peak = 0.0;
        for (f, m) in wrenches {
            let force = self.loads.push_wrench(pass.info, f, m, &mut peak);
            pass.full_outputs(f, m, force, self.full);
        }
        peak
    }
    fn flip(&mut self) {
        self.loads.flip();
        self.full.moment_n_m.iter_mut().for_each(negate);
        self.full.free_moment_n_m.iter_mut().for_each(|v| *v = -*v);
    }
}

impl LinearSink<6> for WithFull<'_> {
    fn kept(&self) -> [usize; 6] {
        [0, 1, 2, 3, 4, 5]
    }
    #[inline(always)]
    fn take<'r>(
        &mut self,
        pass: &SamplePass<'_>,
        outputs: impl Iterator<Item = (&'r [f64], [f64; 6])>,
    ) -> f64 {
        // The loads of [`PlateLoads`] (the same matrix), the plate-frame wrench for the rest.
        let mut peak = 0.0;
        for (s, loads) in outputs {
            let force = self.loads.push_loads(loads, &mut peak);
            let (f, m) = pass.wrench(s);
            pass.full_outputs(f, m, force, self.full);
        }
        peak
    }
}

impl LoadSink for PlateAxisLoads {
    #[inline(always)]
    fn extend_wrenches(
        &mut self,
        pass: &SamplePass<'_>,
        wrenches: impl Iterator<Item = ([f64; 3], [f64; 3])>,
    ) -> f64 {
        // The two rows of lab_from_plate that give the kept components, in the order and with
        // the terms of `rotate` (the same values to the bit); one buffer, written without a
        // capacity check per sample.
        let r = &pass.info.lab_from_plate;
        let (rv, ra) = (r[self.vertical_axis], r[self.axis]);
        let k = r[self.vertical_axis][2];
        let dot = |row: [f64; 3], v: [f64; 3]| row[0] * v[0] + row[1] * v[1] + row[2] * v[2];
        let mut peak = 0.0;
        self.samples.extend(wrenches.map(|(f, m)| {
            let vertical_n = dot(rv, f);
            keep_peak(&mut peak, vertical_n);
            AxisLoad {
                vertical_n,
                force_along_n: dot(ra, f),
                load_moment_along_n_m: k * dot(ra, [-m[1], m[0], 0.0]),
            }
        }));
        peak
    }
    fn flip(&mut self) {
        for s in &mut self.samples {
            *s = AxisLoad {
                vertical_n: -s.vertical_n,
                force_along_n: -s.force_along_n,
                load_moment_along_n_m: -s.load_moment_along_n_m,
            };
        }
    }
}

impl LinearSink<3> for PlateAxisLoads {
    fn kept(&self) -> [usize; 3] {
        // The outputs of the whole loads that give the kept components: the same sums as
        // [`PlateLoads`]'s.
        [self.vertical_axis, self.axis, 3 + self.axis]
    }
    #[inline(always)]
    fn take<'r>(
        &mut self,
        _: &SamplePass<'_>,
        outputs: impl Iterator<Item = (&'r [f64], [f64; 3])>,
    ) -> f64 {
        let mut peak = 0.0;
        self.samples.extend(outputs.map(
            |(_, [vertical_n, force_along_n, load_moment_along_n_m])| {
                keep_peak(&mut peak, vertical_n);
                AxisLoad {
                    vertical_n,
                    force_along_n,
                    load_moment_along_n_m,
                }
            },
        ));
        peak
    }
    #[inline(always)]
    fn take_by_columns(
        &mut self,
        pass: &SamplePass<'_>,
        map: Option<&LinearLoads>,
        values: &[f64],
        nch: usize,
    ) -> Option<f64> {
        // Only the three outputs kept, of the matrix's rows or of the formulas' last step.
        let kept = self.kept();
        let samples = &mut self.samples;
        pass.by_columns(map).then(|| {
            let map = map.map(|m| m.select(kept));
            pass.blocks(map.as_ref(), values, nch, kept, 0, |y, len| {
                let [v, f, l] = y.each_ref().map(|c| &c[..len]);
                samples.extend((0..len).map(|i| AxisLoad {
                    vertical_n: v[i],
                    force_along_n: f[i],
                    load_moment_along_n_m: l[i],
                }));
            })
        })
    }
}

impl PlateLoads {
    /// Push one sample's reaction and load moment (`[force x, y, z, load moment x, y, z]`), its
    /// vertical reaction kept in `peak` ([`keep_peak`]); returns the reaction.
    #[inline(always)]
    fn push_loads(&mut self, [f0, f1, f2, l0, l1, l2]: [f64; 6], peak: &mut f64) -> [f64; 3] {
        let force = [f0, f1, f2];
        keep_peak(peak, force[self.vertical_axis]);
        self.force_n.push(force);
        self.load_moment_n_m.push([l0, l1, l2]);
        force
    }

    /// Push the lab-frame reaction and load moment of one sample's plate-frame wrench `(f, m)`,
    /// its vertical reaction kept in `peak` ([`keep_peak`]); returns the reaction.
    #[inline(always)]
    fn push_wrench(
        &mut self,
        info: &PlateInfo,
        f: [f64; 3],
        m: [f64; 3],
        peak: &mut f64,
    ) -> [f64; 3] {
        let ([f0, f1, f2], [l0, l1, l2]) = lab_loads(info, f, m);
        self.push_loads([f0, f1, f2, l0, l1, l2], peak)
    }

    /// No samples yet, room for `n`, the plate's geometry from `info`.
    fn with_capacity(info: &PlateInfo, n: usize) -> Self {
        PlateLoads {
            force_n: Vec::with_capacity(n),
            load_moment_n_m: Vec::with_capacity(n),
            centre_m: info.centre_m,
            vertical_axis: info.vertical_axis,
            sign: 1.0,
            baseline: Baseline::None,
        }
    }
}

/// The outputs of [`plate_signals`] beyond [`PlateLoads`], with capacity for the samples (each
/// value is pushed once: zero-filling them first cost as much as computing them).
struct FullOutputs {
    moment_n_m: Vec<[f64; 3]>,
    cop_m: Vec<[f64; 3]>,
    free_moment_n_m: Vec<f64>,
}

/// Append every sample to `out` (empty); returns the plate's sign (the samples carry it) and
/// what became of its baseline.
fn loads_into<const M: usize, S: LinearSink<M>>(
    c3d: &C3d,
    info: &PlateInfo,
    opts: &PlateOptions,
    out: &mut S,
) -> (f64, Baseline) {
    let min_fz_n = opts.min_fz_n;
    let a = &c3d.analog;
    let nch = a.channels.len();
    let n = a.n_samples();
    let ch = &info.channels;
    // A plate has at most eight channels (TYPE 3): its per-channel values in arrays (no
    // allocation a plate), zero past its channels.
    let nk = ch.len().min(8);
    let per_channel = |f: &dyn Fn(usize, usize) -> f64| -> [f64; 8] {
        std::array::from_fn(|k| if k < nk { f(k, ch[k]) } else { 0.0 })
    };
    // Baseline of each plate channel (file values), subtracted before any formula (all are linear).
    let window_mean = zero_window(c3d, opts.zero).map(|(lo, hi)| {
        per_channel(&|_, c| (lo..hi).map(|i| a.values[i * nch + c]).sum::<f64>() / (hi - lo) as f64)
    });
    let r = &info.lab_from_plate;
    let v_ax = info.vertical_axis;
    // File-unit values of the plate channels, converted to N and N m.
    let fac = match info.kind {
        2 => per_channel(&|k, c| if k < 3 { 1.0 } else { moment_factor(c3d, c) }),
        // CAL_MATRIX acts on the file's values; its moment rows come out in N x point unit.
        4 => per_channel(&|_, c| 1.0 / a.channels[c].si_factor),
        1 => per_channel(&|k, c| match k {
            3 | 4 => {
                let c = &a.channels[c];
                if c.unit_known && c.si_unit == "m" {
                    1.0
                } else {
                    c3d.points.to_m / c.si_factor
                }
            }
            5 => moment_factor(c3d, c),
            _ => 1.0,
        }),
        _ => per_channel(&|_, _| 1.0),
    };
    let to_m = c3d.points.to_m;
    let wrench = |v: &[f64; 8]| wrench_of_kind(info.kind, info, to_m, v);
    // The window's mean wrench is the wrench of its mean sample (the formulas are linear): a
    // vertical load there is the subject, not an offset.
    let (baseline, baseline_state) = match window_mean {
        None => ([0.0; 8], Baseline::None),
        Some(mean) => {
            let v: [f64; 8] = std::array::from_fn(|k| mean[k] * fac[k]);
            let window_fz_n = rotate(r, wrench(&v).0)[v_ax].abs();
            if opts.zero == ZeroPolicy::Auto && window_fz_n >= LOADED_ZERO_N {
                ([0.0; 8], Baseline::SkippedLoaded { window_fz_n })
            } else {
                (mean, Baseline::Subtracted)
            }
        }
    };
    let pass = SamplePass {
        channels: std::array::from_fn(|k| ch.get(k).copied().unwrap_or(0)),
        n_channels: nk,
        baseline,
        factor: fac,
        info,
        to_m,
        min_fz_n,
    };
    let values = &a.values[..(n * nch).min(a.values.len())];
    // One pass with the upward sign, the sign fixed after it: the largest vertical load must be
    // an upward reaction in the lab, and flipping a sign is exact (the values equal a pass with
    // the sign applied, to the bit).
    let peak = crate::wide::widest(PlatePass::<S, M> {
        pass: &pass,
        values,
        nch,
        out,
    });
    if peak >= 0.0 {
        return (1.0, baseline_state);
    }
    out.flip();
    (-1.0, baseline_state)
}

/// One plate's pass over the analog rows `values` (`nch` values a row) into `out`, compiled for
/// the widest vector instructions ([`crate::wide`]): by its matrix (calibrated plates), by
/// columns where the sink has a pass by columns, else a row at a time; returns the peak.
struct PlatePass<'p, 'a, S, const M: usize> {
    pass: &'p SamplePass<'a>,
    values: &'p [f64],
    nch: usize,
    out: &'p mut S,
}

impl<const M: usize, S: LinearSink<M>> crate::wide::Kernel for PlatePass<'_, '_, S, M> {
    type Output = f64;
    #[inline(always)]
    fn run(self) -> f64 {
        let PlatePass {
            pass,
            values,
            nch,
            out,
        } = self;
        let rows = values.chunks_exact(nch.max(1));
        let map = LinearLoads::of(pass);
        if let Some(peak) = out.take_by_columns(pass, map.as_ref(), values, nch) {
            return peak;
        }
        match map {
            Some(map) => map.select(out.kept()).take_into(pass, rows, out),
            None => pass.run_kind(rows, out),
        }
    }
}

/// The plate-frame wrench at the surface centre (N, N m) of one sample's channel values in N and
/// N m (at most 8 channels: TYPE 3), by the plate type `kind` (a constant where the caller's loop
/// is one type).
#[inline(always)]
fn wrench_of_kind(kind: i64, info: &PlateInfo, to_m: f64, v: &[f64; 8]) -> ([f64; 3], [f64; 3]) {
    let o = info.origin_used_m;
    match kind {
        3 => {
            let (a_, b_) = (o[0], o[1]);
            let f = [v[0] + v[1], v[2] + v[3], v[4] + v[5] + v[6] + v[7]];
            let m = [
                b_ * (v[4] + v[5] - v[6] - v[7]),
                a_ * (-v[4] + v[5] + v[6] - v[7]),
                b_ * (v[1] - v[0]) + a_ * (v[2] - v[3]),
            ];
            let d = cross(f, [0.0, 0.0, o[2]]);
            (f, [m[0] + d[0], m[1] + d[1], m[2] + d[2]])
        }
        1 => {
            let f = [v[0], v[1], v[2]];
            let cop = [v[3], v[4], 0.0];
            let tz = [0.0, 0.0, v[5]];
            // Moment about the surface centre of a force at the COP plus the free moment.
            let m = cross(cop, f);
            (f, [m[0] + tz[0], m[1] + tz[1], m[2] + tz[2]])
        }
        _ => {
            let mut x = [v[0], v[1], v[2], v[3], v[4], v[5]];
            if let Some(cal) = &info.cal_matrix {
                let mut y = [0.0; 6];
                for (yi, row) in y.iter_mut().zip(cal) {
                    *yi = row.iter().zip(&x).map(|(a, b)| a * b).sum();
                }
                // Moments come out in N x point unit.
                for yk in &mut y[3..] {
                    *yk *= to_m;
                }
                x = y;
            }
            let f = [x[0], x[1], x[2]];
            let d = cross(f, o);
            (f, [x[3] + d[0], x[4] + d[1], x[5] + d[2]])
        }
    }
}

/// What one plate's pass over the analog rows needs: its channels, their baselines (file values)
/// and factors to N and N m.
struct SamplePass<'a> {
    /// The plate's channels (the first `n_channels`; at most 8).
    channels: [usize; 8],
    n_channels: usize,
    baseline: [f64; 8],
    factor: [f64; 8],
    info: &'a PlateInfo,
    to_m: f64,
    min_fz_n: f64,
}

impl SamplePass<'_> {
    /// [`SamplePass::run`] with the plate's type and channel count as constants where they are
    /// the type's own (6, or 8 for TYPE 3).
    #[inline(always)]
    fn run_kind<'r, S: LoadSink>(&self, rows: impl Iterator<Item = &'r [f64]>, out: &mut S) -> f64 {
        match (self.info.kind, self.n_channels) {
            (3, 8) => self.run::<3, 8, S>(rows, out),
            (3, _) => self.run::<3, 0, S>(rows, out),
            (1, 6) => self.run::<1, 6, S>(rows, out),
            (1, _) => self.run::<1, 0, S>(rows, out),
            (_, 6) => self.run::<2, 6, S>(rows, out),
            _ => self.run::<2, 0, S>(rows, out),
        }
    }

    /// The plate-frame wrench of one analog row `s` (N and N m at the surface centre, upward
    /// sign), by the plate's formulas.
    #[inline(always)]
    fn wrench(&self, s: &[f64]) -> ([f64; 3], [f64; 3]) {
        self.wrench_of_values(&self.values(s))
    }

    /// The plate channels of analog row `s` in N and N m, less their baselines.
    #[inline(always)]
    fn values(&self, s: &[f64]) -> [f64; 8] {
        let mut v = [0.0; 8];
        for k in 0..self.n_channels.min(8) {
            v[k] = (s[self.channels[k]] - self.baseline[k]) * self.factor[k];
        }
        v
    }

    /// The plate-frame wrench of channel values `v` in N and N m.
    #[inline(always)]
    fn wrench_of_values(&self, v: &[f64; 8]) -> ([f64; 3], [f64; 3]) {
        wrench_of_kind(self.info.kind, self.info, self.to_m, v)
    }

    /// The lab reaction and load moment of channel values `v` in N and N m, by the formulas:
    /// force x, y, z, load moment x, y, z.
    fn lab_loads_of_values(&self, v: &[f64; 8]) -> [f64; 6] {
        let (f, m) = self.wrench_of_values(v);
        let (force, load) = lab_loads(self.info, f, m);
        [force[0], force[1], force[2], load[0], load[1], load[2]]
    }

    /// Outputs `kept` of [`SamplePass::lab_loads_of_values`] of analog row `s` (out of the hot
    /// loop: the rows whose channels are not all finite).
    #[cold]
    #[inline(never)]
    fn lab_loads_kept<const M: usize>(&self, s: &[f64], kept: [usize; M]) -> [f64; M] {
        let l = self.lab_loads_of_values(&self.values(s));
        kept.map(|j| l[j])
    }

    /// Whether [`SamplePass::blocks`] computes this plate's loads: by its matrix `map`, or by
    /// the formulas where they go by columns.
    fn by_columns(&self, map: Option<&LinearLoads>) -> bool {
        map.is_some() || self.formula_columns_apply()
    }

    /// Whether [`SamplePass::formula_columns`] computes this plate's loads: six channels and the
    /// wrench of TYPE 2 (types 2 and 4 without a calibration matrix), or eight and TYPE 3's.
    fn formula_columns_apply(&self) -> bool {
        match self.info.kind {
            3 => self.n_channels == 8,
            1 => false,
            _ => self.n_channels == 6 && self.info.cal_matrix.is_none(),
        }
    }

    /// Hand `emit` the loads `outputs` (of force x, y, z, load moment x, y, z; `map`'s rows
    /// where it is given) of each block of analog rows of `values` (`nch` values a row) with the
    /// upward sign, by `map` (a calibrated plate's matrix) or by the formulas of
    /// [`wrench_of_kind`] (TYPE 2 or 3) and [`lab_loads`]; returns the lab vertical reaction
    /// (output `vertical`) of largest magnitude. A block of rows at a time: the plate's channels
    /// gathered into columns,
    /// then each step down the columns ([`SamplePass::formula_columns`],
    /// [`LinearLoads::columns`]), where the compiler keeps the coefficients in registers for the
    /// block and works on several samples an instruction (a row at a time they did not fit the
    /// registers: Eb015pi's formulas 10.5 -> 8.7 ns a plate sample on SSE2).
    #[inline(always)]
    fn blocks<const M: usize>(
        &self,
        map: Option<&LinearLoads<M>>,
        values: &[f64],
        nch: usize,
        outputs: [usize; M],
        vertical: usize,
        mut emit: impl FnMut(&[[f64; LOAD_BLOCK]; M], usize),
    ) -> f64 {
        let nch = nch.max(1);
        // The formulas' loads do not use TYPE 2's sixth channel (the moment about the vertical).
        let used = match (map, self.info.kind) {
            (Some(_), _) => 6,
            (None, 3) => 8,
            (None, _) => 5,
        };
        let channel = self.channels;
        let mut x: Inputs = [[0.0; LOAD_BLOCK]; 8];
        let mut y = [[0.0; LOAD_BLOCK]; M];
        let mut peak = 0.0;
        for rows in values.chunks(nch * LOAD_BLOCK) {
            let len = rows.len() / nch;
            // A channel at a time: its index checked once for the block, not at every row.
            for (col, &c) in x[..used].iter_mut().zip(&channel) {
                for (x, s) in col.iter_mut().zip(rows.chunks_exact(nch)) {
                    *x = s[c];
                }
            }
            match map {
                Some(map) => map.columns(self, rows, nch, &mut x, len, &mut y),
                None if self.info.kind == 3 => self.formula_columns_3(&mut x, len, outputs, &mut y),
                None => self.formula_columns(&mut x, len, outputs, &mut y),
            }
            keep_peak_of(&mut peak, &y[vertical][..len]);
            emit(&y, len);
        }
        peak
    }

    /// The whole loads (force x, y, z, load moment x, y, z) of a block of `len` rows from the
    /// plate's channel columns `x` (file values of the first five: the loads do not use the
    /// moment about the vertical; made N and N m less their baselines in place) by the formulas
    /// of [`wrench_of_kind`] (TYPE 2) and [`lab_loads`]: the same operations in the same order
    /// as a row at a time, so the same values to the bit.
    #[inline(always)]
    fn formula_columns<const M: usize>(
        &self,
        x: &mut Inputs,
        len: usize,
        outputs: [usize; M],
        y: &mut [[f64; LOAD_BLOCK]; M],
    ) {
        let o = self.info.origin_used_m;
        self.in_newtons(&mut x[..5], len);
        // The stored moment plus cross(f, origin), as wrench_of_kind.
        let [f0, f1, f2, m0, m1, ..] = x.each_mut().map(|c| &mut c[..len]);
        for i in 0..len {
            m0[i] += f1[i] * o[2] - f2[i] * o[1];
            m1[i] += f2[i] * o[0] - f0[i] * o[2];
        }
        let [f0, f1, f2, m0, m1, ..] = x.each_ref().map(|c| &c[..len]);
        self.lab_columns([f0, f1, f2], [m0, m1], outputs, y);
    }

    /// The channel columns `x` (file values, the first `len` of each) less their baselines, in
    /// N and N m, in place ([`SamplePass::values`] down the columns).
    #[inline(always)]
    fn in_newtons(&self, x: &mut [[f64; LOAD_BLOCK]], len: usize) {
        for ((x, bl), f) in x.iter_mut().zip(self.baseline).zip(self.factor) {
            x[..len].iter_mut().for_each(|x| *x = (*x - bl) * f);
        }
    }

    /// [`SamplePass::formula_columns`] of a TYPE 3 plate (eight channels, all used: the
    /// formulas of [`wrench_of_kind`]'s TYPE 3 in their order).
    #[inline(always)]
    fn formula_columns_3<const M: usize>(
        &self,
        x: &mut Inputs,
        len: usize,
        outputs: [usize; M],
        y: &mut [[f64; LOAD_BLOCK]; M],
    ) {
        let o = self.info.origin_used_m;
        let (a_, b_) = (o[0], o[1]);
        self.in_newtons(x, len);
        // A sample's force and moment from its eight values, written over its first five (no
        // block of its own to zero for each block).
        let [v0, v1, v2, v3, v4, v5, v6, v7] = x.each_mut().map(|c| &mut c[..len]);
        for i in 0..len {
            let v = [v0[i], v1[i], v2[i], v3[i], v4[i], v5[i], v6[i], v7[i]];
            let f = [v[0] + v[1], v[2] + v[3], v[4] + v[5] + v[6] + v[7]];
            // The moment about the vertical is not used by the loads.
            let m = [
                b_ * (v[4] + v[5] - v[6] - v[7]),
                a_ * (-v[4] + v[5] + v[6] - v[7]),
            ];
            let d = [f[1] * o[2] - f[2] * 0.0, f[2] * 0.0 - f[0] * o[2]];
            (v0[i], v1[i], v2[i]) = (f[0], f[1], f[2]);
            (v3[i], v4[i]) = (m[0] + d[0], m[1] + d[1]);
        }
        let [f0, f1, f2, m0, m1, ..] = x.each_ref().map(|c| &c[..len]);
        self.lab_columns([f0, f1, f2], [m0, m1], outputs, y);
    }

    /// [`lab_loads`] down the columns: the plate-frame force `f` and the moment's first two
    /// components `m` (all the load moment uses) into `outputs` of the lab reaction and load
    /// moment (force x, y, z, load moment x, y, z), `y`.
    #[inline(always)]
    fn lab_columns<const M: usize>(
        &self,
        f: [&[f64]; 3],
        m: [&[f64]; 2],
        outputs: [usize; M],
        y: &mut [[f64; LOAD_BLOCK]; M],
    ) {
        let r = &self.info.lab_from_plate;
        let k = r[self.info.vertical_axis][2];
        let len = f[0].len();
        let ([f0, f1, f2], [m0, m1]) = (f, m);
        for (&j, y) in outputs.iter().zip(y) {
            let y = &mut y[..len];
            if j < 3 {
                // Row j of rotate(r, f).
                let [a, b, c] = r[j];
                for i in 0..len {
                    y[i] = a * f0[i] + b * f1[i] + c * f2[i];
                }
            } else {
                // k times row j - 3 of rotate(r, [-m_y, m_x, 0]).
                let [a, b, c] = r[(j - 3).min(2)];
                for i in 0..len {
                    y[i] = k * (a * -m1[i] + b * m0[i] + c * 0.0);
                }
            }
        }
    }

    /// Append a sample per row of the analog `rows` to `out` (empty), with the upward sign (+1);
    /// returns the lab vertical force of largest magnitude. `KIND` is the plate type (2 stands
    /// for 2 and 4, whose wrench is the same with or without a calibration matrix); `NK` the
    /// number of channels, 0 for `self.n_channels`.
    #[inline(always)]
    fn run<'r, const KIND: i64, const NK: usize, S: LoadSink>(
        &self,
        rows: impl Iterator<Item = &'r [f64]>,
        out: &mut S,
    ) -> f64 {
        let wrenches = rows.map(|s| {
            let mut v = [0.0; 8];
            let nk = if NK > 0 { NK } else { self.n_channels };
            for k in 0..nk.min(8) {
                v[k] = (s[self.channels[k]] - self.baseline[k]) * self.factor[k];
            }
            wrench_of_kind(KIND, self.info, self.to_m, &v)
        });
        out.extend_wrenches(self, wrenches)
    }

    /// Push one sample's moment, COP and free moment to `full`, from its plate-frame wrench
    /// `(f, m)` and its lab-frame reaction `fl`.
    #[inline(always)]
    fn full_outputs(&self, f: [f64; 3], m: [f64; 3], fl: [f64; 3], full: &mut FullOutputs) {
        let (info, r, v_ax) = (
            self.info,
            &self.info.lab_from_plate,
            self.info.vertical_axis,
        );
        let centre = info.centre_m;
        full.moment_n_m.push(rotate(r, m));
        if fl[v_ax].abs() < self.min_fz_n || f[2] == 0.0 {
            full.cop_m.push([f64::NAN; 3]);
            full.free_moment_n_m.push(f64::NAN);
            return;
        }
        let mut cop = [-m[1] / f[2], m[0] / f[2], 0.0];
        if let Some(p) = &info.cop_poly {
            // The coefficients apply to the COP in the file's length unit (mm in practice).
            let u = self.to_m;
            let (x, y) = (cop[0] / u, cop[1] / u);
            let dx = (p[0] * y.powi(4) + p[1] * y * y + p[2]) * x.powi(3)
                + (p[3] * y.powi(4) + p[4] * y * y + p[5]) * x;
            let dy = (p[6] * x.powi(4) + p[7] * x * x + p[8]) * y.powi(3)
                + (p[9] * x.powi(4) + p[10] * x * x + p[11]) * y;
            cop[0] -= dx * u;
            cop[1] -= dy * u;
        }
        let t = sub(m, cross(cop, f));
        let cl = rotate(r, cop);
        full.cop_m
            .push([cl[0] + centre[0], cl[1] + centre[1], cl[2] + centre[2]]);
        full.free_moment_n_m.push(rotate(r, t)[v_ax]);
    }
}

/// The loads of a calibrated plate (TYPE 4) are linear in its channels: a sample's lab reaction
/// and load moment ([`PlateLoads`]) are a matrix times its channel values less their baselines,
/// 36 multiply-adds instead of the calibration matrix's 36, two rotations and a cross product:
/// two thirds of the time a sample for the whole loads, half for the loads along an axis.
/// (Types 2 and 3 keep their formulas: on their sparse terms these cost less than a dense
/// matrix, measured.)
///
/// The matrix is built from the formulas themselves ([`wrench_of_kind`], [`lab_loads`]): column
/// `k` is the loads of channel `k` at one file unit (its factor to N or N m) and the others zero.
/// A sum in another order rounds differently: the loads equal the formulas' to a few units in
/// the last place of their largest term (`calibrated_loads_are_the_formulas` checks 1e-12 of
/// it). A sample with a channel that is not a finite number goes through the formulas, so a gap
/// in a channel spoils the loads it spoils there and no others.
///
/// Outputs `j < M` of an analog row `s`: `sum over k of column[k][j] (s[channel[k]] -
/// baseline[k])`, summed in `k` order from zero ([`LinearLoads::select`] keeps some of them, the
/// same sums).
#[derive(Clone, Copy)]
struct LinearLoads<const M: usize = 6> {
    /// The plate's six analog channels.
    channel: [usize; 6],
    /// The first of them where they are consecutive (one bounds check a row).
    first: Option<usize>,
    /// Their baselines (file values).
    baseline: [f64; 6],
    /// Their coefficients, one per output: for the whole loads the lab reaction (N) x, y, z and
    /// the load moment $F_v (p - c)$ (N m) x, y, z.
    column: [[f64; M]; 6],
    /// The outputs of the whole loads (force x, y, z, load moment x, y, z) these are.
    kept: [usize; M],
}

impl LinearLoads {
    /// The matrix of `pass`'s plate where it has a calibration matrix (TYPE 4, six channels);
    /// `None` for the others.
    fn of(pass: &SamplePass<'_>) -> Option<Self> {
        pass.info.cal_matrix?;
        if pass.n_channels != 6 {
            return None;
        }
        let channel: [usize; 6] = std::array::from_fn(|k| pass.channels[k]);
        let consecutive = (1..6).all(|k| channel[k] == channel[0] + k);
        Some(LinearLoads {
            channel,
            first: consecutive.then_some(channel[0]),
            baseline: std::array::from_fn(|k| pass.baseline[k]),
            column: std::array::from_fn(|k| {
                let mut v = [0.0; 8];
                v[k] = pass.factor[k];
                pass.lab_loads_of_values(&v)
            }),
            kept: [0, 1, 2, 3, 4, 5],
        })
    }
}

impl<const M: usize> LinearLoads<M> {
    /// Outputs `rows` of these (their terms, sums and order unchanged).
    fn select<const K: usize>(&self, rows: [usize; K]) -> LinearLoads<K> {
        LinearLoads {
            channel: self.channel,
            first: self.first,
            baseline: self.baseline,
            column: self.column.map(|c| rows.map(|j| c[j])),
            kept: rows.map(|j| self.kept[j]),
        }
    }

    /// Feed `sink` the outputs of each analog row of `rows`: the matrix's where the plate's
    /// channels are finite, the formulas' elsewhere ([`SamplePass::lab_loads_kept`]); returns
    /// the sink's peak.
    #[inline(always)]
    fn take_into<'r, S: LinearSink<M>>(
        &self,
        pass: &SamplePass<'_>,
        rows: impl Iterator<Item = &'r [f64]>,
        sink: &mut S,
    ) -> f64 {
        macro_rules! go {
            ($gather:expr) => {
                sink.take(
                    pass,
                    rows.map(|s| {
                        let o = self.apply(&$gather(s));
                        (s, o.unwrap_or_else(|| pass.lab_loads_kept(s, self.kept)))
                    }),
                )
            };
        }
        match self.first {
            Some(c) => go!(|s: &[f64]| {
                let x = &s[c..c + 6];
                std::array::from_fn(|k| x[k])
            }),
            None => go!(|s: &[f64]| std::array::from_fn(|k| s[self.channel[k]])),
        }
    }

    /// The outputs of the plate's channel values `raw`, or `None` where one is not finite.
    #[inline(always)]
    fn apply(&self, raw: &[f64; 6]) -> Option<[f64; M]> {
        let mut o = [0.0; M];
        for ((x, b), ck) in raw.iter().zip(&self.baseline).zip(&self.column) {
            let u = x - b;
            for (oj, cj) in o.iter_mut().zip(ck) {
                *oj += cj * u;
            }
        }
        // A channel that is not finite leaves no output finite (c inf and 0 nan are not), and
        // finite channels leave them all finite (the coefficients are a few thousand at most):
        // one test of the outputs, without a branch per output.
        let finite = o.iter().fold(true, |all, x| all & x.is_finite());
        finite.then_some(o)
    }

    /// The outputs of a block of `len` analog `rows` (`nch` values a row) from the plate's six
    /// channel columns `x` (file values, less their baselines in place), each output down the
    /// columns: [`LinearLoads::apply`]'s sums in its order (the same values to the bit), the
    /// formulas' ([`SamplePass::lab_loads_kept`]) in a row whose outputs are not all finite.
    #[inline(always)]
    fn columns(
        &self,
        pass: &SamplePass<'_>,
        rows: &[f64],
        nch: usize,
        x: &mut Inputs,
        len: usize,
        y: &mut [[f64; LOAD_BLOCK]; M],
    ) {
        for (x, b) in x.iter_mut().zip(&self.baseline) {
            x[..len].iter_mut().for_each(|x| *x -= b);
        }
        let u = x.each_ref().map(|c| &c[..len]);
        // A sample's six values once for all the outputs (an output at a time loaded them for
        // each): each output's sum in its order, the same values to the bit.
        let c: [[f64; 6]; M] = std::array::from_fn(|j| std::array::from_fn(|k| self.column[k][j]));
        for i in 0..len {
            let v: [f64; 6] = std::array::from_fn(|k| u[k][i]);
            for (y, c) in y.iter_mut().zip(&c) {
                let mut sum = 0.0;
                for k in 0..6 {
                    sum += c[k] * v[k];
                }
                y[i] = sum;
            }
        }
        // One test of the block without a branch a sample, then the rows where it fails.
        let finite = y
            .iter()
            .all(|c| c[..len].iter().fold(true, |all, v| all & v.is_finite()));
        if finite {
            return;
        }
        for (i, s) in rows.chunks_exact(nch.max(1)).take(len).enumerate() {
            if !y.iter().all(|c| c[i].is_finite()) {
                let l = pass.lab_loads_kept(s, self.kept);
                for (c, l) in y.iter_mut().zip(l) {
                    c[i] = l;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A calibrated plate in a random pose (any lab axis may be its vertical), with a random
    /// calibration matrix and origin.
    fn random_plate(rng: &mut ChaCha8Rng) -> PlateInfo {
        let mut v = || std::array::from_fn::<f64, 3, _>(|_| rng.random_range(-1.0..1.0));
        let (a, b) = (v(), v());
        let x = super::super::unit(a);
        let z = super::super::unit(cross(x, b));
        let y = cross(z, x);
        let vertical_axis = (0..3)
            .max_by(|&i, &j| z[i].abs().total_cmp(&z[j].abs()))
            .unwrap();
        let cal = std::array::from_fn(|i| {
            std::array::from_fn(|j| {
                let off = rng.random_range(-0.05..0.05);
                if i == j { 1.0 + off } else { off }
            })
        });
        PlateInfo {
            number: 1,
            kind: 4,
            corners_m: [[0.0; 3]; 4],
            origin_stored_m: [0.0; 3],
            origin_used_m: [
                rng.random_range(-0.01..0.01),
                rng.random_range(-0.01..0.01),
                -rng.random_range(0.02..0.06),
            ],
            channels: vec![],
            cal_matrix: Some(cal),
            cop_poly: None,
            lab_from_plate: [[x[0], y[0], z[0]], [x[1], y[1], z[1]], [x[2], y[2], z[2]]],
            centre_m: [0.3, 0.2, 0.0],
            vertical_axis,
            notes: vec![],
        }
    }

    /// A pass over six channels `channels` of `info` with random baselines and `factor`.
    fn random_pass<'a>(
        rng: &mut ChaCha8Rng,
        info: &'a PlateInfo,
        channels: [usize; 8],
        factor: [f64; 8],
    ) -> SamplePass<'a> {
        SamplePass {
            channels,
            n_channels: 6,
            baseline: std::array::from_fn(|k| {
                if k < 6 {
                    rng.random_range(-5.0..5.0)
                } else {
                    0.0
                }
            }),
            factor,
            info,
            to_m: 1e-3,
            min_fz_n: 20.0,
        }
    }

    #[test]
    fn the_peak_of_a_block_is_the_peak_kept_value_by_value() {
        // Ties of magnitude with either sign, NaNs, infinities and signed zeros, from various
        // starting peaks: the same value, to the bit.
        let mut rng = ChaCha8Rng::seed_from_u64(41);
        let pool = [
            0.0,
            -0.0,
            3.0,
            -3.0,
            7.5,
            -7.5,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1e-300,
        ];
        for _ in 0..2000 {
            let n = rng.random_range(0..12);
            let values: Vec<f64> = (0..n)
                .map(|_| pool[rng.random_range(0..pool.len())])
                .collect();
            let start = [0.0, -3.0, 7.5, -0.0][rng.random_range(0..4)];
            let (mut one, mut block) = (start, start);
            for &v in &values {
                keep_peak(&mut one, v);
            }
            keep_peak_of(&mut block, &values);
            assert_eq!(block.to_bits(), one.to_bits(), "{values:?} from {start}");
        }
    }

    #[test]
    fn the_widest_instructions_give_the_same_values() {
        // Each plate pass and the net COP, dispatched to the processor's widest instructions
        // and run as compiled for the baseline, on random plates of types 2 and 4 with gaps.
        use super::super::net::NetCopWrench;
        use crate::wide::{Kernel, widest};
        let mut rng = ChaCha8Rng::seed_from_u64(31);
        let nch = 9;
        for trial in 0..12 {
            let mut info = random_plate(&mut rng);
            if trial % 2 == 0 {
                info.kind = 2;
                info.cal_matrix = None;
            }
            let pass = random_pass(
                &mut rng,
                &info,
                [8, 1, 2, 3, 6, 5, 0, 0],
                [1.0, 1.0, 1.0, 1e-3, 1e-3, 1e-3, 0.0, 0.0],
            );
            let mut rows: Vec<f64> = (0..333 * nch)
                .map(|_| rng.random_range(-3e4..3e4))
                .collect();
            rows[40 * nch + 2] = f64::NAN;
            rows[41 * nch + 6] = f64::INFINITY;
            let both = |run: &dyn Fn(&mut PlateLoads, &mut PlateAxisLoads) -> (f64, f64)| {
                let mut loads = PlateLoads::with_capacity(&info, 0);
                let mut along = PlateAxisLoads {
                    axis: trial % 3,
                    vertical_axis: info.vertical_axis,
                    ..PlateAxisLoads::default()
                };
                let peaks = run(&mut loads, &mut along);
                format!("{peaks:?} {loads:?} {along:?}")
            };
            let narrow = both(&|l, a| {
                let (values, out) = (&rows[..], l);
                let p = PlatePass::<_, 6> {
                    pass: &pass,
                    values,
                    nch,
                    out,
                }
                .run();
                let q = PlatePass::<_, 3> {
                    pass: &pass,
                    values,
                    nch,
                    out: a,
                }
                .run();
                (p, q)
            });
            let wide = both(&|l, a| {
                let (values, out) = (&rows[..], l);
                let p = widest(PlatePass::<_, 6> {
                    pass: &pass,
                    values,
                    nch,
                    out,
                });
                let q = widest(PlatePass::<_, 3> {
                    pass: &pass,
                    values,
                    nch,
                    out: a,
                });
                (p, q)
            });
            assert_eq!(wide, narrow, "trial {trial}");
            // The net COP of this plate and a shifted copy.
            let mut a = PlateLoads::with_capacity(&info, 0);
            PlatePass::<_, 6> {
                pass: &pass,
                values: &rows,
                nch,
                out: &mut a,
            }
            .run();
            let mut b = a.clone();
            b.force_n.rotate_left(7);
            let plates = [&a, &b];
            let (mut wide, mut narrow) = (Vec::new(), Vec::new());
            widest(NetCopWrench {
                plates: &plates,
                min_total_fz_n: 20.0,
                out: &mut wide,
            });
            NetCopWrench {
                plates: &plates,
                min_total_fz_n: 20.0,
                out: &mut narrow,
            }
            .run();
            assert_eq!(format!("{wide:?}"), format!("{narrow:?}"), "trial {trial}");
        }
    }

    #[test]
    fn the_formulas_by_columns_are_the_rows_to_the_bit() {
        // TYPE 2 and TYPE 3 plates in random poses, channels consecutive or scattered, 300 rows
        // (two full blocks and a part) with gaps: the pass by columns equals the pass a row at
        // a time.
        let mut rng = ChaCha8Rng::seed_from_u64(29);
        let nch = 10;
        for trial in 0..40 {
            let kind = if trial < 20 { 2 } else { 3 };
            let mut info = random_plate(&mut rng);
            info.kind = kind;
            info.cal_matrix = None;
            let channels: [usize; 8] = match (kind, trial % 2) {
                (2, 0) => [3, 4, 5, 6, 7, 8, 0, 0],
                (2, _) => [9, 1, 7, 0, 4, 8, 0, 0],
                (_, 0) => [2, 3, 4, 5, 6, 7, 8, 9],
                _ => [9, 1, 7, 0, 4, 8, 3, 5],
            };
            // TYPE 2's moments in N mm; TYPE 3's eight channels are forces.
            let factor = std::array::from_fn(|k| match (kind, k) {
                (3, _) | (_, 0..3) => 1.0,
                (_, 3..6) => rng.random_range(1e-4..1e-2),
                _ => 0.0,
            });
            let mut pass = random_pass(&mut rng, &info, channels, factor);
            if kind == 3 {
                pass.n_channels = 8;
                pass.baseline = std::array::from_fn(|_| rng.random_range(-20.0..20.0));
            }
            assert!(pass.formula_columns_apply());
            let vertical: &[usize] = if kind == 3 {
                &channels[4..8]
            } else {
                &channels[2..3]
            };
            let n = 300;
            let mut rows: Vec<f64> = (0..n * nch)
                .map(|i| {
                    if vertical.contains(&(i % nch)) {
                        rng.random_range(-900.0..-50.0)
                    } else {
                        rng.random_range(-3e4..3e4)
                    }
                })
                .collect();
            rows[7 * nch + channels[4]] = f64::NAN;
            rows[130 * nch + channels[0]] = f64::INFINITY;
            rows[299 * nch + channels[3]] = f64::NEG_INFINITY;
            // A row equal to the baselines (zero loads, signed zeros).
            for k in 0..pass.n_channels {
                rows[200 * nch + channels[k]] = pass.baseline[k];
            }
            let mut by_rows = PlateLoads::with_capacity(&info, n);
            let peak_rows = pass.run_kind(rows.chunks_exact(nch), &mut by_rows);
            let mut by_columns = PlateLoads::with_capacity(&info, n);
            let peak_columns = by_columns
                .take_by_columns(&pass, None, &rows, nch)
                .expect("a pass by columns");
            assert_eq!(peak_columns.to_bits(), peak_rows.to_bits(), "trial {trial}");
            assert_eq!(by_columns.force_n.len(), n);
            let bits = |v: &[[f64; 3]]| -> Vec<[u64; 3]> {
                v.iter().map(|x| x.map(f64::to_bits)).collect()
            };
            assert_eq!(
                bits(&by_columns.force_n),
                bits(&by_rows.force_n),
                "trial {trial}"
            );
            assert_eq!(
                bits(&by_columns.load_moment_n_m),
                bits(&by_rows.load_moment_n_m),
                "trial {trial}"
            );
            // Along each axis, by columns (the three outputs alone) and a row at a time.
            for axis in 0..3 {
                let along = || PlateAxisLoads {
                    axis,
                    vertical_axis: info.vertical_axis,
                    ..PlateAxisLoads::default()
                };
                let (mut by_rows, mut by_columns) = (along(), along());
                let peak_rows = pass.run_kind(rows.chunks_exact(nch), &mut by_rows);
                let peak_columns = by_columns
                    .take_by_columns(&pass, None, &rows, nch)
                    .expect("a pass by columns");
                assert_eq!(peak_columns.to_bits(), peak_rows.to_bits(), "trial {trial}");
                assert_eq!(by_columns.samples.len(), n);
                assert_eq!(axis_bits(&by_columns), axis_bits(&by_rows), "trial {trial}");
            }
        }
    }

    /// The bits of every sample of `a`.
    fn axis_bits(a: &PlateAxisLoads) -> Vec<[u64; 3]> {
        a.samples
            .iter()
            .map(|q| [q.vertical_n, q.force_along_n, q.load_moment_along_n_m].map(f64::to_bits))
            .collect()
    }

    #[test]
    fn calibrated_loads_are_the_formulas() {
        let mut rng = ChaCha8Rng::seed_from_u64(17);
        let nch = 10;
        for trial in 0..40 {
            let info = random_plate(&mut rng);
            // Consecutive channels from 2, or scattered ones (the gathered path).
            let channels: [usize; 8] = if trial % 2 == 0 {
                [2, 3, 4, 5, 6, 7, 0, 0]
            } else {
                [9, 1, 7, 0, 4, 8, 0, 0]
            };
            let pass = random_pass(
                &mut rng,
                &info,
                channels,
                [1.0, 1.0, 1.0, 1e-3, 1e-3, 1e-3, 0.0, 0.0],
            );
            let mut rows: Vec<f64> = (0..200 * nch)
                .map(|i| {
                    let c = i % nch;
                    if c == channels[2] {
                        rng.random_range(-900.0..-50.0)
                    } else {
                        rng.random_range(-3e4..3e4)
                    }
                })
                .collect();
            // Gaps: a not-a-number and infinities in one channel each, at three rows.
            rows[7 * nch + channels[4]] = f64::NAN;
            rows[8 * nch + channels[0]] = f64::INFINITY;
            rows[9 * nch + channels[5]] = f64::NEG_INFINITY;
            let map = LinearLoads::of(&pass).unwrap();
            let mut loads = PlateLoads::with_capacity(&info, 200);
            let peak =
                map.select(loads.kept())
                    .take_into(&pass, rows.chunks_exact(nch), &mut loads);
            assert_eq!(loads.force_n.len(), 200);
            let mut finite_rows = 0;
            for (i, s) in rows.chunks_exact(nch).enumerate() {
                let want = pass.lab_loads_of_values(&pass.values(s));
                let (f, l) = (loads.force_n[i], loads.load_moment_n_m[i]);
                let got = [f[0], f[1], f[2], l[0], l[1], l[2]];
                if want.iter().all(|x| x.is_finite()) {
                    finite_rows += 1;
                    // Within 1e-12 of the sum of the terms' magnitudes.
                    let u: Vec<f64> = (0..6).map(|k| s[channels[k]] - pass.baseline[k]).collect();
                    for j in 0..6 {
                        let scale: f64 = (0..6).map(|k| (map.column[k][j] * u[k]).abs()).sum();
                        assert!(
                            (got[j] - want[j]).abs() <= 1e-12 * scale,
                            "trial {trial} row {i} output {j}: {} vs {}",
                            got[j],
                            want[j]
                        );
                    }
                } else {
                    // Rows with a gap are the formulas', to the bit.
                    assert!(i == 7 || i == 8 || i == 9, "row {i}");
                    assert_eq!(
                        got.map(f64::to_bits),
                        want.map(f64::to_bits),
                        "trial {trial} row {i}"
                    );
                }
            }
            assert_eq!(finite_rows, 197);
            // The pass by columns gives the rows' values to the bit (the same sums in the same
            // order; the same rows through the formulas).
            let mut by_columns = PlateLoads::with_capacity(&info, 200);
            let peak_columns = by_columns
                .take_by_columns(&pass, Some(&map), &rows, nch)
                .expect("a pass by columns");
            assert_eq!(peak_columns.to_bits(), peak.to_bits());
            assert_eq!(
                format!("{by_columns:?}"),
                format!("{loads:?}"),
                "trial {trial}"
            );
            // The peak is the first vertical reaction of largest magnitude.
            let best = loads
                .force_n
                .iter()
                .map(|f| f[info.vertical_axis])
                .fold(0.0, |p: f64, v| if v.abs() > p.abs() { v } else { p });
            assert_eq!(peak.to_bits(), best.to_bits());
            // Along each axis: the whole loads' components, to the bit.
            for axis in 0..3 {
                let mut along = PlateAxisLoads {
                    samples: Vec::new(),
                    axis,
                    centre_m: info.centre_m,
                    vertical_axis: info.vertical_axis,
                    sign: 1.0,
                    baseline: Baseline::None,
                };
                let peak_rows =
                    map.select(along.kept())
                        .take_into(&pass, rows.chunks_exact(nch), &mut along);
                // By columns, the three outputs alone: the same values to the bit.
                let mut by_columns = PlateAxisLoads {
                    samples: Vec::new(),
                    ..along.clone()
                };
                let peak_columns = by_columns
                    .take_by_columns(&pass, Some(&map), &rows, nch)
                    .expect("a pass by columns");
                assert_eq!(peak_columns.to_bits(), peak_rows.to_bits());
                assert_eq!(axis_bits(&by_columns), axis_bits(&along), "trial {trial}");
                for (q, (f, l)) in along
                    .samples
                    .iter()
                    .zip(loads.force_n.iter().zip(&loads.load_moment_n_m))
                {
                    let v = info.vertical_axis;
                    assert_eq!(
                        [q.vertical_n, q.force_along_n, q.load_moment_along_n_m].map(f64::to_bits),
                        [f[v], f[axis], l[axis]].map(f64::to_bits)
                    );
                }
            }
        }
    }
}
