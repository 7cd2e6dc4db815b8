//! Zero-phase Butterworth filtering and derivatives of sampled signals.
//!
//! # Filter
//! A digital Butterworth low-pass of order $N$ designed as scipy's `butter(N, fc, fs=fs)`, with
//! its arithmetic (to the last bit of the coefficients): the analog prototype poles
//! $-e^{i\pi m/(2N)}$, the cutoff prewarped to $\Omega_c = 2 f_s \tan(\pi f_c / f_s)$, the bilinear
//! transform, unit gain at DC; applied as a transposed direct-form II filter (scipy's
//! `lfilter`). Zero phase: forward then backward (`filtfilt`), with odd padding at both ends and the
//! steady-state initial conditions of `lfilter_zi` scaled by the first sample of each pass.
//!
//! **Cutoff convention.** `cutoff_hz` is the design cutoff of each pass, as in the paper and in
//! scipy: the single pass is -3 dB there, the forward-backward result -6 dB (its -3 dB point is at
//! about 0.80 `cutoff_hz` for order 2). [`winter_corrected_cutoff_hz`] gives the design cutoff whose
//! forward-backward -3 dB point is a wanted frequency.
//!
//! **Padding.** [`Padding::Scipy`] reproduces scipy's default (`padlen = 3 max(len(a), len(b))`, 9
//! samples for order 2); [`Padding::Seconds`] pads by a duration (about 1 s by default in comzmp), which
//! short trials need (the filtfilt impulse response lasts about 0.5 s at 2 Hz).
//!
//! Written here because it is a few dozen lines that must match scipy to 1e-12; the filter crates
//! tried (see the project's notes) pad differently or lack initial conditions.
//!
//! ## Reference
//! Kaneta, Murai, Sugihara, section III ("a second-order Butterworth filter with 2 Hz of cutoff");
//! D. A. Winter, *Biomechanics and Motor Control of Human Movement* (the cutoff correction).

/// Errors of filter design.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FilterError {
    /// The cutoff must lie between 0 and the Nyquist frequency.
    #[error(
        "cutoff {cutoff_hz} Hz is not between 0 and the Nyquist frequency {nyquist_hz} Hz; lower the cutoff or check the sample rate"
    )]
    CutoffAboveNyquist {
        /// Cutoff asked for.
        cutoff_hz: f64,
        /// Half the sample rate.
        nyquist_hz: f64,
    },
    /// Order 1 to 4 (in transfer-function form, higher orders at low cutoffs lose precision).
    #[error("filter order {order} is not supported: use 1 to 4 (the paper uses 2)")]
    BadOrder {
        /// Order asked for.
        order: usize,
    },
    /// Too few samples for the padding.
    #[error(
        "{len} samples are too few for a padding of {padlen}: the signal needs more than the padding"
    )]
    TooShort {
        /// Samples.
        len: usize,
        /// Padding.
        padlen: usize,
    },
}

/// A digital filter in transfer-function form, `a[0] = 1`.
#[derive(Debug, Clone, PartialEq)]
pub struct Filter {
    /// Numerator.
    pub b: Vec<f64>,
    /// Denominator (`a[0] = 1`).
    pub a: Vec<f64>,
}

/// A complex number as numpy computes with it (`(re, im)`): the same operations in the same
/// order, so that the design below rounds as scipy's does.
type Cx = (f64, f64);

/// numpy's complex division (Smith's algorithm with a reciprocal).
fn cx_div(a: Cx, b: Cx) -> Cx {
    let ((ar, ai), (br, bi)) = (a, b);
    if br.abs() >= bi.abs() {
        let rat = bi / br;
        let scl = 1.0 / (br + bi * rat);
        ((ar + ai * rat) * scl, (ai - ar * rat) * scl)
    } else {
        let rat = br / bi;
        let scl = 1.0 / (bi + br * rat);
        ((ar * rat + ai) * scl, (ai * rat - ar) * scl)
    }
}

/// The coefficients of $\prod_k (z - r_k)$, highest power first: numpy's `poly`, one
/// `convolve(a, [1, -r])` per root, each output a complex dot product summed as BLAS `zdotu`
/// sums it (real and imaginary product sums apart, then combined).
fn poly(roots: &[Cx]) -> Vec<Cx> {
    let mut a: Vec<Cx> = vec![(1.0, 0.0)];
    for &(rr, ri) in roots {
        let v: [Cx; 2] = [(1.0, 0.0), (-rr, -ri)];
        a = (0..=a.len())
            .map(|i| {
                let mut d = [0.0f64; 4];
                for (j, &(yr, yi)) in v.iter().enumerate() {
                    if let Some(&(xr, xi)) = i.checked_sub(j).and_then(|k| a.get(k)) {
                        d[0] += xr * yr;
                        d[1] += xi * yi;
                        d[2] += xr * yi;
                        d[3] += xi * yr;
                    }
                }
                (d[0] - d[1], d[2] + d[3])
            })
            .collect();
    }
    a
}

/// Design a Butterworth low-pass filter: scipy's `butter(order, cutoff_hz, fs=sample_rate_hz)`
/// step for step (`buttap`, `lp2lp_zpk`, `bilinear_zpk`, `zpk2tf` with numpy's arithmetic), so that
/// the coefficients are scipy's to the last bit. That matters: at low normalised cutoffs the
/// transfer-function form is so sensitive that one unit in the last place of `a` moves the filtered
/// signal by 5e-10 of its size (order 4 at 6 Hz of 1000 Hz).
pub fn butter_lowpass(
    order: usize,
    cutoff_hz: f64,
    sample_rate_hz: f64,
) -> Result<Filter, FilterError> {
    if !(1..=4).contains(&order) {
        return Err(FilterError::BadOrder { order });
    }
    let nyq = 0.5 * sample_rate_hz;
    if !(cutoff_hz > 0.0 && cutoff_hz < nyq) {
        return Err(FilterError::CutoffAboveNyquist {
            cutoff_hz,
            nyquist_hz: nyq,
        });
    }
    let pi = std::f64::consts::PI;
    let n = order as f64;
    // iirfilter: the cutoff normalised to Nyquist, prewarped with fs = 2.
    let wn = 2.0 * cutoff_hz / sample_rate_hz;
    let fs = 2.0;
    let warped = 2.0 * fs * (pi * wn / fs).tan();
    // buttap: poles -exp(i pi m / (2N)), m = -N+1, -N+3, ..., N-1; lp2lp_zpk: times the cutoff.
    let analog: Vec<Cx> = (0..order)
        .map(|k| {
            let m = 2.0 * k as f64 - n + 1.0;
            let phi = pi * m / (2.0 * n);
            let (pr, pi_) = (-phi.cos(), -phi.sin());
            (warped * pr, warped * pi_)
        })
        .collect();
    let gain_analog = warped.powf(n);
    // bilinear_zpk with fs2 = 2 fs: z = (fs2 + p) / (fs2 - p), all zeros at -1.
    let fs2 = 2.0 * fs;
    let digital: Vec<Cx> = analog
        .iter()
        .map(|&(pr, pi_)| cx_div((fs2 + pr, pi_), (fs2 - pr, -pi_)))
        .collect();
    let prod = analog.iter().fold((1.0, 0.0), |(ar, ai): Cx, &(pr, pi_)| {
        let (br, bi) = (fs2 - pr, -pi_);
        (ar * br - ai * bi, ar * bi + ai * br)
    });
    let k = gain_analog * cx_div((1.0, 0.0), prod).0;
    // zpk2tf: b = k poly(-1, ..., -1), a = poly(poles) (real: the poles are conjugate pairs).
    let b = poly(&vec![(-1.0, 0.0); order])
        .iter()
        .map(|c| k * c.0)
        .collect();
    let a = poly(&digital).iter().map(|c| c.0).collect();
    Ok(Filter { b, a })
}

/// The design cutoff (Hz) whose forward-backward filter of `order` is -3 dB at `wanted_hz`
/// (Winter's correction: for order 2, `wanted_hz / 0.802`).
pub fn winter_corrected_cutoff_hz(order: usize, wanted_hz: f64) -> f64 {
    // |H|^2 = 1/(1 + (f/fc)^(2N)) per pass; two passes: (1 + (f/fc)^(2N))^-1 = 1/sqrt(2).
    let c = (2f64.sqrt() - 1.0).powf(1.0 / (2.0 * order as f64));
    wanted_hz / c
}

impl Filter {
    /// Steady-state initial conditions for a unit step (what scipy's `lfilter_zi` solves for),
    /// exact to the last bit.
    ///
    /// The state of the transposed direct form after a unit step has settled is
    /// $z_k = \sum_{j > k} (b_j - a_j G)$ with the DC gain $G = \sum b / \sum a$, the solution of
    /// scipy's $(I - C^T) z = b_{1:} - a_{1:} b_0$. scipy solves that system by LU in doubles, which
    /// at low normalised cutoffs is off by up to 10^6 units in the last place (order 4 at 6 Hz of
    /// 1000 Hz), enough to move its filtered signal by 1e-10 of its size. Here the sums run in
    /// double-double arithmetic (`Dd`), so each $z_k$ is the exact value rounded once. A
    /// filter without a steady state ($\sum a = 0$, a pole at $z = 1$) starts from rest.
    pub fn lfilter_zi(&self) -> Vec<f64> {
        let n = self.a.len().max(self.b.len());
        let coef = |v: &[f64], i: usize| Dd::from(v.get(i).copied().unwrap_or(0.0));
        let (a, b) = (&self.a, &self.b);
        let sum = |v: &[f64]| (0..n).fold(Dd::ZERO, |s, i| s.add(coef(v, i)));
        let sum_a = sum(a);
        if sum_a.hi() == 0.0 {
            return vec![0.0; n.saturating_sub(1)];
        }
        let gain = sum(b).div(sum_a);
        let mut zi = vec![0.0; n.saturating_sub(1)];
        let mut tail = Dd::ZERO;
        for k in (0..n.saturating_sub(1)).rev() {
            tail = tail.add(coef(b, k + 1)).sub(coef(a, k + 1).mul(gain));
            zi[k] = tail.to_f64();
        }
        zi
    }

    /// Filter `x` (scipy `lfilter` with initial state `zi`), transposed direct form II.
    pub fn lfilter(&self, x: &[f64], zi: &[f64]) -> Vec<f64> {
        // Orders 1 to 4 (every design here) run with their coefficients and state in registers.
        match self.a.len().max(self.b.len()) {
            2 => self.lfilter_fixed::<2>(x, zi),
            3 => self.lfilter_fixed::<3>(x, zi),
            4 => self.lfilter_fixed::<4>(x, zi),
            5 => self.lfilter_fixed::<5>(x, zi),
            _ => self.lfilter_any(x, zi),
        }
    }

    /// [`Filter::lfilter`] for `N` coefficients: the same operations in the same order (scipy's),
    /// the last state `z[N - 1]` a constant 0.
    fn lfilter_fixed<const N: usize>(&self, x: &[f64], zi: &[f64]) -> Vec<f64> {
        let padded = |v: &[f64]| -> [f64; N] {
            let mut c = [0.0; N];
            for (i, ci) in c.iter_mut().enumerate() {
                *ci = v.get(i).copied().unwrap_or(0.0);
            }
            c
        };
        let (a, b) = (padded(&self.a), padded(&self.b));
        let mut z = padded(&zi[..zi.len().min(N - 1)]);
        let mut y = Vec::with_capacity(x.len());
        for &xi in x {
            let yi = b[0] * xi + z[0];
            for k in 0..N - 1 {
                z[k] = b[k + 1] * xi + z[k + 1] - a[k + 1] * yi;
            }
            y.push(yi);
        }
        y
    }

    /// [`Filter::lfilter`] for any number of coefficients.
    fn lfilter_any(&self, x: &[f64], zi: &[f64]) -> Vec<f64> {
        let n = self.a.len().max(self.b.len());
        let a = |i: usize| self.a.get(i).copied().unwrap_or(0.0);
        let b = |i: usize| self.b.get(i).copied().unwrap_or(0.0);
        let mut z: Vec<f64> = (0..n.saturating_sub(1))
            .map(|i| zi.get(i).copied().unwrap_or(0.0))
            .collect();
        let mut y = Vec::with_capacity(x.len());
        for &xi in x {
            let yi = b(0) * xi + z.first().copied().unwrap_or(0.0);
            for k in 0..n.saturating_sub(1) {
                let next = if k + 2 < n { z[k + 1] } else { 0.0 };
                z[k] = b(k + 1) * xi + next - a(k + 1) * yi;
            }
            y.push(yi);
        }
        y
    }
}

/// A double-double number `hi + lo` (about 106 bits), for sums that cancel: the error-free sum and
/// product (Knuth's two-sum, the fused multiply-add) of Dekker, Knuth and Shewchuk.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Dd(f64, f64);

impl From<f64> for Dd {
    fn from(x: f64) -> Self {
        Dd(x, 0.0)
    }
}

impl Dd {
    const ZERO: Dd = Dd(0.0, 0.0);

    fn two_sum(a: f64, b: f64) -> Dd {
        let s = a + b;
        let bb = s - a;
        Dd(s, (a - (s - bb)) + (b - bb))
    }
    fn quick_two_sum(a: f64, b: f64) -> Dd {
        let s = a + b;
        Dd(s, b - (s - a))
    }
    fn hi(self) -> f64 {
        self.0
    }
    fn add(self, o: Dd) -> Dd {
        let s = Self::two_sum(self.0, o.0);
        let t = Self::two_sum(self.1, o.1);
        let r = Self::quick_two_sum(s.0, s.1 + t.0);
        Self::quick_two_sum(r.0, r.1 + t.1)
    }
    fn sub(self, o: Dd) -> Dd {
        self.add(Dd(-o.0, -o.1))
    }
    fn mul(self, o: Dd) -> Dd {
        let p = self.0 * o.0;
        let e = self.0.mul_add(o.0, -p) + (self.0 * o.1 + self.1 * o.0);
        Self::quick_two_sum(p, e)
    }
    fn div(self, o: Dd) -> Dd {
        let q1 = self.0 / o.0;
        let r = self.sub(o.mul(Dd::from(q1)));
        let q2 = r.0 / o.0;
        let r = r.sub(o.mul(Dd::from(q2)));
        let q3 = r.0 / o.0;
        Self::quick_two_sum(q1, q2).add(Dd::from(q3))
    }
    fn to_f64(self) -> f64 {
        self.0 + self.1
    }
}

/// Padding of the zero-phase filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Padding {
    /// scipy's default: odd padding of `3 max(len(a), len(b))` samples.
    Scipy,
    /// Odd padding of this many seconds (limited to the signal length minus one).
    Seconds(f64),
}

/// Zero-phase filtering (scipy `filtfilt` with `padtype='odd'`).
pub fn filtfilt(filter: &Filter, x: &[f64], padlen: usize) -> Result<Vec<f64>, FilterError> {
    let n = x.len();
    if n <= padlen {
        return Err(FilterError::TooShort { len: n, padlen });
    }
    let mut ext = Vec::with_capacity(n + 2 * padlen);
    for i in (1..=padlen).rev() {
        ext.push(2.0 * x[0] - x[i]);
    }
    ext.extend_from_slice(x);
    for i in 1..=padlen {
        ext.push(2.0 * x[n - 1] - x[n - 1 - i]);
    }
    let zi = filter.lfilter_zi();
    let z0: Vec<f64> = zi.iter().map(|z| z * ext[0]).collect();
    let mut y = filter.lfilter(&ext, &z0);
    y.reverse();
    let z1: Vec<f64> = zi.iter().map(|z| z * y[0]).collect();
    let mut y = filter.lfilter(&y, &z1);
    y.reverse();
    Ok(y[padlen..padlen + n].to_vec())
}

/// [`filtfilt`] of `L` signals of one length at once, each result equal to [`filtfilt`]'s to the
/// bit: the same operations in the same order per signal, with the `L` recursions interleaved so
/// that the processor runs them side by side (one recursion waits on its previous output; `L` of
/// them fill the wait). The backward pass runs over the forward output in place, from its end.
pub fn filtfilt_many<const L: usize>(
    filter: &Filter,
    xs: [&[f64]; L],
    padlen: usize,
) -> Result<[Vec<f64>; L], FilterError> {
    let n = xs.first().map_or(0, |x| x.len());
    match filter.a.len().max(filter.b.len()) {
        _ if xs.iter().any(|x| x.len() != n) || L == 0 => {
            let mut out: [Vec<f64>; L] = std::array::from_fn(|_| Vec::new());
            for (o, x) in out.iter_mut().zip(xs) {
                *o = filtfilt(filter, x, padlen)?;
            }
            Ok(out)
        }
        _ if n <= padlen => Err(FilterError::TooShort { len: n, padlen }),
        2 => Ok(filtfilt_lanes::<L, 2>(filter, xs, padlen)),
        3 => Ok(filtfilt_lanes::<L, 3>(filter, xs, padlen)),
        4 => Ok(filtfilt_lanes::<L, 4>(filter, xs, padlen)),
        5 => Ok(filtfilt_lanes::<L, 5>(filter, xs, padlen)),
        _ => {
            let mut out: [Vec<f64>; L] = std::array::from_fn(|_| Vec::new());
            for (o, x) in out.iter_mut().zip(xs) {
                *o = filtfilt(filter, x, padlen)?;
            }
            Ok(out)
        }
    }
}

/// [`filtfilt_many`] for `N` coefficients and `L` signals of length `> padlen`: [`filtfilt`]'s
/// padding, initial states and recursion ([`Filter::lfilter`]'s fixed-order form) lane by lane.
fn filtfilt_lanes<const L: usize, const N: usize>(
    filter: &Filter,
    xs: [&[f64]; L],
    padlen: usize,
) -> [Vec<f64>; L] {
    let mut p = Lanes::<L, N>::new(filter, xs, padlen);
    let mut z = p.start(0);
    for v in p.ext.iter_mut() {
        *v = tdf2_step(&p.a, &p.b, &mut z, *v);
    }
    let mut z = p.start(p.ext.len() - 1);
    for v in p.ext.iter_mut().rev() {
        *v = tdf2_step(&p.a, &p.b, &mut z, *v);
    }
    p.finish()
}

/// `L` signals of one length, padded as [`filtfilt`] pads them, and the coefficients of their
/// filter in the fixed-order form of [`Filter::lfilter`] (`N` of each).
struct Lanes<const L: usize, const N: usize> {
    a: [f64; N],
    b: [f64; N],
    zi: [f64; N],
    /// The padded signals, lane by lane; each pass overwrites them with its output.
    ext: Vec<[f64; L]>,
    n: usize,
    padlen: usize,
}

impl<const L: usize, const N: usize> Lanes<L, N> {
    /// `xs` of length `> padlen` (and at least 2), padded.
    fn new(filter: &Filter, xs: [&[f64]; L], padlen: usize) -> Self {
        let n = xs[0].len();
        let coef =
            |v: &[f64]| -> [f64; N] { std::array::from_fn(|i| v.get(i).copied().unwrap_or(0.0)) };
        let zi = filter.lfilter_zi();
        let mut ext: Vec<[f64; L]> = Vec::with_capacity(n + 2 * padlen);
        for i in (1..=padlen).rev() {
            ext.push(std::array::from_fn(|l| 2.0 * xs[l][0] - xs[l][i]));
        }
        ext.extend((0..n).map(|i| std::array::from_fn(|l| xs[l][i])));
        for i in 1..=padlen {
            ext.push(std::array::from_fn(|l| {
                2.0 * xs[l][n - 1] - xs[l][n - 1 - i]
            }));
        }
        Lanes {
            a: coef(&filter.a),
            b: coef(&filter.b),
            zi: coef(&zi[..zi.len().min(N - 1)]),
            ext,
            n,
            padlen,
        }
    }

    /// The initial state of a pass that starts at sample `at` of `ext`.
    fn start(&self, at: usize) -> [[f64; L]; N] {
        let first = self.ext[at];
        std::array::from_fn(|k| std::array::from_fn(|l| self.zi[k] * first[l]))
    }

    /// The signals' part of the output, lane by lane.
    fn finish(self) -> [Vec<f64>; L] {
        let part = &self.ext[self.padlen..self.padlen + self.n];
        std::array::from_fn(|l| part.iter().map(|v| v[l]).collect())
    }
}

/// The outputs of [`filtfilt_two`]: each set's signals, filtered.
pub type TwoSets<const L1: usize, const L2: usize> = ([Vec<f64>; L1], [Vec<f64>; L2]);

/// One step of the transposed direct form II on every lane (`lfilter_fixed`'s arithmetic), with
/// coefficients `a` and `b` and state `z`.
#[inline(always)]
fn tdf2_step<const L: usize, const N: usize>(
    a: &[f64; N],
    b: &[f64; N],
    z: &mut [[f64; L]; N],
    xi: [f64; L],
) -> [f64; L] {
    let yi: [f64; L] = std::array::from_fn(|l| b[0] * xi[l] + z[0][l]);
    for k in 0..N - 1 {
        for l in 0..L {
            z[k][l] = b[k + 1] * xi[l] + z[k + 1][l] - a[k + 1] * yi[l];
        }
    }
    yi
}

/// [`filtfilt_many`] of two sets of signals, all of one length, each set with its own filter and
/// padding, in one pass over both: each result equal to [`filtfilt`]'s to the bit (each set's
/// operations in their order, the two sets' recursions interleaved so that each fills the other's
/// wait for its previous output: the second set costs little more than its memory traffic).
pub fn filtfilt_two<const L1: usize, const L2: usize>(
    first: (&Filter, [&[f64]; L1], usize),
    second: (&Filter, [&[f64]; L2], usize),
) -> Result<TwoSets<L1, L2>, FilterError> {
    let order = |f: &Filter| f.a.len().max(f.b.len());
    let n = first.1.first().map_or(0, |x| x.len());
    let same_length = first.1.iter().chain(&second.1).all(|x| x.len() == n);
    match (order(first.0), order(second.0)) {
        (3, 3) if same_length && L1 > 0 && L2 > 0 && n > first.2 && n > second.2 => {
            if first.2 >= second.2 {
                Ok(filtfilt_two_lanes::<L1, L2, 3, 3>(first, second))
            } else {
                let (b, a) = filtfilt_two_lanes::<L2, L1, 3, 3>(second, first);
                Ok((a, b))
            }
        }
        _ => Ok((
            filtfilt_many(first.0, first.1, first.2)?,
            filtfilt_many(second.0, second.1, second.2)?,
        )),
    }
}

/// [`filtfilt_two`] with `N1` and `N2` coefficients and the first set's padding at least the
/// second's: the second set's padded samples align with the first's from `d` on, the difference
/// of the paddings, and each step of the overlap advances both.
fn filtfilt_two_lanes<const L1: usize, const L2: usize, const N1: usize, const N2: usize>(
    first: (&Filter, [&[f64]; L1], usize),
    second: (&Filter, [&[f64]; L2], usize),
) -> TwoSets<L1, L2> {
    let mut p = Lanes::<L1, N1>::new(first.0, first.1, first.2);
    let mut q = Lanes::<L2, N2>::new(second.0, second.1, second.2);
    let (d, len_q) = (first.2 - second.2, q.ext.len());
    let (mut zp, mut zq) = (p.start(0), q.start(0));
    {
        let (head, rest) = p.ext.split_at_mut(d);
        let (mid, tail) = rest.split_at_mut(len_q);
        for v in head.iter_mut() {
            *v = tdf2_step(&p.a, &p.b, &mut zp, *v);
        }
        for (v, w) in mid.iter_mut().zip(q.ext.iter_mut()) {
            *v = tdf2_step(&p.a, &p.b, &mut zp, *v);
            *w = tdf2_step(&q.a, &q.b, &mut zq, *w);
        }
        for v in tail.iter_mut() {
            *v = tdf2_step(&p.a, &p.b, &mut zp, *v);
        }
    }
    let (mut zp, mut zq) = (p.start(p.ext.len() - 1), q.start(len_q - 1));
    {
        let (head, rest) = p.ext.split_at_mut(d);
        let (mid, tail) = rest.split_at_mut(len_q);
        for v in tail.iter_mut().rev() {
            *v = tdf2_step(&p.a, &p.b, &mut zp, *v);
        }
        for (v, w) in mid.iter_mut().zip(q.ext.iter_mut()).rev() {
            *v = tdf2_step(&p.a, &p.b, &mut zp, *v);
            *w = tdf2_step(&q.a, &q.b, &mut zq, *w);
        }
        for v in head.iter_mut().rev() {
            *v = tdf2_step(&p.a, &p.b, &mut zp, *v);
        }
    }
    (p.finish(), q.finish())
}

/// The odd padding (samples) of [`butter_filtfilt`] for `filter` on `len` samples at
/// `sample_rate_hz`.
pub fn padding_samples(
    filter: &Filter,
    padding: Padding,
    len: usize,
    sample_rate_hz: f64,
) -> usize {
    match padding {
        Padding::Scipy => 3 * filter.a.len().max(filter.b.len()),
        Padding::Seconds(s) => ((s * sample_rate_hz).round() as usize).min(len.saturating_sub(1)),
    }
}

/// [`butter_filtfilt`] of `L` signals of one length at once ([`filtfilt_many`]: each result
/// equal to [`butter_filtfilt`]'s to the bit).
pub fn butter_filtfilt_many<const L: usize>(
    xs: [&[f64]; L],
    order: usize,
    cutoff_hz: f64,
    sample_rate_hz: f64,
    padding: Padding,
) -> Result<[Vec<f64>; L], FilterError> {
    let f = butter_lowpass(order, cutoff_hz, sample_rate_hz)?;
    let len = xs.first().map_or(0, |x| x.len());
    filtfilt_many(&f, xs, padding_samples(&f, padding, len, sample_rate_hz))
}

/// One set of signals of [`butter_filtfilt_two`]: the signals, the Butterworth's order and
/// cutoff (Hz), and the padding.
pub type ButterSet<'a, const L: usize> = ([&'a [f64]; L], usize, f64, Padding);

/// [`butter_filtfilt_many`] of two sets of signals sampled at `sample_rate_hz`, each with its own
/// Butterworth and padding, in one pass ([`filtfilt_two`]: each result equal to
/// [`butter_filtfilt`]'s to the bit). The first set's errors come first.
pub fn butter_filtfilt_two<const L1: usize, const L2: usize>(
    first: ButterSet<'_, L1>,
    second: ButterSet<'_, L2>,
    sample_rate_hz: f64,
) -> Result<TwoSets<L1, L2>, FilterError> {
    let f1 = butter_lowpass(first.1, first.2, sample_rate_hz)?;
    let f2 = butter_lowpass(second.1, second.2, sample_rate_hz)?;
    let len = |xs: &[&[f64]]| xs.first().map_or(0, |x| x.len());
    let pad1 = padding_samples(&f1, first.3, len(&first.0), sample_rate_hz);
    let pad2 = padding_samples(&f2, second.3, len(&second.0), sample_rate_hz);
    filtfilt_two((&f1, first.0, pad1), (&f2, second.0, pad2))
}

/// Zero-phase Butterworth low-pass of a signal sampled at `sample_rate_hz`.
pub fn butter_filtfilt(
    x: &[f64],
    order: usize,
    cutoff_hz: f64,
    sample_rate_hz: f64,
    padding: Padding,
) -> Result<Vec<f64>, FilterError> {
    let f = butter_lowpass(order, cutoff_hz, sample_rate_hz)?;
    filtfilt(&f, x, padding_samples(&f, padding, x.len(), sample_rate_hz))
}

/// Central differences (one-sided at the ends): the derivative of `x` sampled every `dt_s`, same
/// length and time stamps as `x`.
pub fn derivative(x: &[f64], dt_s: f64) -> Vec<f64> {
    let n = x.len();
    if n < 2 {
        return vec![0.0; n];
    }
    (0..n)
        .map(|i| {
            if i == 0 {
                (x[1] - x[0]) / dt_s
            } else if i == n - 1 {
                (x[n - 1] - x[n - 2]) / dt_s
            } else {
                (x[i + 1] - x[i - 1]) / (2.0 * dt_s)
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[allow(clippy::float_cmp)]
    fn the_design_is_scipys_to_the_last_bit_and_the_steady_state_is_exact() {
        // scipy.signal.butter(2, 2.0, fs=100.0) and butter(4, 6.0, fs=1000.0), printed with repr.
        let f = butter_lowpass(2, 2.0, 100.0).unwrap();
        assert_eq!(
            f.b,
            [
                0.0036216815149286417,
                0.007243363029857283,
                0.0036216815149286417
            ]
        );
        assert_eq!(f.a, [1.0, -1.822694925196308, 0.8371816512560226]);
        let f = butter_lowpass(4, 6.0, 1000.0).unwrap();
        assert_eq!(
            f.a,
            [
                1.0,
                -3.90149030263364,
                5.709294001762513,
                -3.713979922239714,
                0.9061781468094345
            ]
        );
        assert_eq!(f.b[0], 1.2023116209030059e-07);
        // The steady state in exact rationals (Python's fractions), rounded once; scipy's LU
        // gives 0.9999998799616322, -2.901490904348841, ... (10^6 ulps away).
        assert_eq!(
            f.lfilter_zi(),
            [
                0.9999998798393851,
                -2.9014909039941426,
                2.8078023767841724,
                -0.9061780266422008
            ]
        );
        // A unit step from that state stays at the DC gain of the rounded coefficients, 1 + 7e-11.
        let y = f.lfilter(&[1.0; 50], &f.lfilter_zi());
        assert!(y.iter().all(|v| (v - 1.0).abs() < 1e-10), "{y:?}");
    }

    #[test]
    fn the_fixed_order_filters_equal_the_general_one_bit_for_bit() {
        let x: Vec<f64> = (0..500)
            .map(|i| (i as f64 * 0.37).sin() + 1e-3 * i as f64)
            .collect();
        for order in 1..=4 {
            let f = butter_lowpass(order, 3.0, 250.0).unwrap();
            let zi: Vec<f64> = f.lfilter_zi().iter().map(|z| z * x[0]).collect();
            let (fast, any) = (f.lfilter(&x, &zi), f.lfilter_any(&x, &zi));
            assert!(
                fast.iter()
                    .zip(&any)
                    .all(|(p, q)| p.to_bits() == q.to_bits()),
                "order {order}"
            );
        }
    }

    #[test]
    fn many_signals_at_once_equal_one_at_a_time_bit_for_bit() {
        let sig = |k: usize| -> Vec<f64> {
            (0..700)
                .map(|i| {
                    (i as f64 * 0.011 * (k + 1) as f64).sin() + 0.3 * k as f64 - 1e-3 * i as f64
                })
                .collect()
        };
        let (x0, x1, x2, x3) = (sig(0), sig(1), sig(2), sig(3));
        for order in 1..=4 {
            for padding in [
                Padding::Scipy,
                Padding::Seconds(0.5),
                Padding::Seconds(100.0),
            ] {
                let one = |x: &[f64]| butter_filtfilt(x, order, 2.0, 200.0, padding).unwrap();
                let same = |p: &[f64], q: &[f64]| {
                    p.len() == q.len() && p.iter().zip(q).all(|(a, b)| a.to_bits() == b.to_bits())
                };
                let four =
                    butter_filtfilt_many([&x0, &x1, &x2, &x3], order, 2.0, 200.0, padding).unwrap();
                for (got, x) in four.iter().zip([&x0, &x1, &x2, &x3]) {
                    assert!(same(got, &one(x)), "order {order}, {padding:?}");
                }
                let [single] = butter_filtfilt_many([&x2], order, 2.0, 200.0, padding).unwrap();
                assert!(same(&single, &one(&x2)));
            }
        }
        // Signals of different lengths fall back to one at a time; too short is refused.
        let [p, q] =
            butter_filtfilt_many([&x0, &x1[..300]], 2, 2.0, 200.0, Padding::Scipy).unwrap();
        assert_eq!((p.len(), q.len()), (700, 300));
        let f = butter_lowpass(2, 2.0, 200.0).unwrap();
        assert!(filtfilt_many(&f, [&x0[..5], &x1[..5]], 9).is_err());
    }

    #[test]
    fn two_sets_in_one_pass_equal_each_signal_alone_bit_for_bit() {
        let sig = |k: usize| -> Vec<f64> {
            (0..900)
                .map(|i| (i as f64 * 0.007 * (k + 2) as f64).cos() - 0.2 * k as f64)
                .collect()
        };
        let (x0, x1, x2) = (sig(0), sig(1), sig(2));
        let same = |p: &[f64], q: &[f64]| {
            p.len() == q.len() && p.iter().zip(q).all(|(a, b)| a.to_bits() == b.to_bits())
        };
        // Either set's padding the longer (and equal), orders whose pass is fused (2 and 2) and
        // others (the fallback, one set after the other).
        for (pad1, pad2) in [
            (Padding::Seconds(1.0), Padding::Seconds(0.2)),
            (Padding::Scipy, Padding::Seconds(0.5)),
            (Padding::Seconds(0.3), Padding::Seconds(0.3)),
        ] {
            for (o1, o2) in [(2, 2), (3, 2), (2, 1)] {
                let (p, q) = butter_filtfilt_two(
                    ([&x0, &x1], o1, 2.0, pad1),
                    ([&x2, &x0, &x1], o2, 20.0, pad2),
                    1000.0,
                )
                .unwrap();
                let one = |x: &[f64], o, c, pad| butter_filtfilt(x, o, c, 1000.0, pad).unwrap();
                let case = format!("{o1} {o2} {pad1:?} {pad2:?}");
                assert!(same(&p[0], &one(&x0, o1, 2.0, pad1)), "{case}");
                assert!(same(&p[1], &one(&x1, o1, 2.0, pad1)), "{case}");
                for (got, x) in q.iter().zip([&x2, &x0, &x1]) {
                    assert!(same(got, &one(x, o2, 20.0, pad2)), "{case}");
                }
            }
        }
        // The first set's errors come first; too short for a padding is refused.
        let bad = butter_filtfilt_two(
            ([&x0], 2, 600.0, Padding::Scipy),
            ([&x1], 9, 2.0, Padding::Scipy),
            1000.0,
        );
        assert!(
            matches!(bad, Err(FilterError::CutoffAboveNyquist { .. })),
            "{bad:?}"
        );
        let short = butter_filtfilt_two(
            ([&x0[..50]], 2, 2.0, Padding::Scipy),
            ([&x1[..50]], 2, 20.0, Padding::Seconds(1.0)),
            1000.0,
        );
        assert!(
            short.is_ok(),
            "a padding is limited to the signal: {short:?}"
        );
        let f = butter_lowpass(2, 2.0, 1000.0).unwrap();
        assert!(filtfilt_two((&f, [&x0[..5]], 9), (&f, [&x1[..5]], 2)).is_err());
    }

    #[test]
    fn second_order_matches_the_closed_form() {
        let f = butter_lowpass(2, 2.0, 1000.0).unwrap();
        let k = (std::f64::consts::PI * 2.0 / 1000.0).tan();
        let norm = 1.0 / (1.0 + 2f64.sqrt() * k + k * k);
        let b0 = k * k * norm;
        assert!((f.b[0] - b0).abs() < 1e-15 && (f.b[1] - 2.0 * b0).abs() < 1e-15);
        assert!((f.a[1] - 2.0 * (k * k - 1.0) * norm).abs() < 1e-14);
        assert!((f.a[2] - (1.0 - 2f64.sqrt() * k + k * k) * norm).abs() < 1e-14);
    }

    #[test]
    fn a_ramp_stays_a_ramp_and_the_cutoff_halves_the_amplitude() {
        let fs = 200.0;
        let x: Vec<f64> = (0..2000).map(|i| 0.01 * i as f64).collect();
        let y = butter_filtfilt(&x, 2, 2.0, fs, Padding::Seconds(1.0)).unwrap();
        // Exact away from the ends; within the padding's decayed start transient at the ends.
        for (i, (a, b)) in x.iter().zip(&y).enumerate() {
            let tol = if (400..1600).contains(&i) { 1e-9 } else { 1e-4 };
            assert!((a - b).abs() < tol, "{i}: {a} {b}");
        }
        // A sine at the design cutoff: forward-backward gain 1/2 (-6 dB).
        let s: Vec<f64> = (0..20000)
            .map(|i| (2.0 * std::f64::consts::PI * 2.0 * i as f64 / fs).sin())
            .collect();
        let y = butter_filtfilt(&s, 2, 2.0, fs, Padding::Seconds(1.0)).unwrap();
        let amp = y[5000..15000].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!((amp - 0.5).abs() < 2e-3, "{amp}");
        // Winter: design 2 / 0.802 Hz for -3 dB at 2 Hz.
        assert!((winter_corrected_cutoff_hz(2, 2.0) - 2.0 / 0.802).abs() < 2e-3);
    }

    #[test]
    fn zero_phase_means_time_reversal_symmetry() {
        let x: Vec<f64> = (0..500).map(|i| ((i * 37 % 101) as f64).sin()).collect();
        // Symmetric up to the initial-condition transients, which 3 s of padding make negligible.
        let y = butter_filtfilt(&x, 2, 5.0, 100.0, Padding::Seconds(3.0)).unwrap();
        let mut xr = x.clone();
        xr.reverse();
        let mut yr = butter_filtfilt(&xr, 2, 5.0, 100.0, Padding::Seconds(3.0)).unwrap();
        yr.reverse();
        for (a, b) in y.iter().zip(&yr) {
            assert!((a - b).abs() < 1e-9, "{a} {b}");
        }
    }

    #[test]
    fn steady_state_initial_conditions_for_every_order() {
        for order in 1..=4 {
            let f = butter_lowpass(order, 3.0, 250.0).unwrap();
            let zi = f.lfilter_zi();
            let y = f.lfilter(&[1.0; 50], &zi);
            for v in y {
                assert!((v - 1.0).abs() < 1e-9, "order {order}: {v}");
            }
        }
    }

    #[test]
    fn derivative_of_t_squared() {
        let dt = 0.01;
        let x: Vec<f64> = (0..100).map(|i| (i as f64 * dt).powi(2)).collect();
        let d = derivative(&x, dt);
        for (i, v) in d.iter().enumerate().skip(1).take(98) {
            assert!((v - 2.0 * i as f64 * dt).abs() < 1e-12);
        }
    }

    #[test]
    fn bad_designs_are_refused() {
        assert!(butter_lowpass(2, 600.0, 1000.0).is_err());
        assert!(butter_lowpass(0, 2.0, 1000.0).is_err());
        assert!(butter_filtfilt(&[1.0; 5], 2, 2.0, 1000.0, Padding::Scipy).is_err());
    }
}
