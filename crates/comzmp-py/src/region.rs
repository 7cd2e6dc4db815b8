//! The exact stable region of a controller (`comzmp region`) with vectorised membership, and
//! phase portraits (`comzmp portrait`).

use crate::errors;
use comzmp_core::geometry::PhaseBox;
use comzmp_core::model::{ClosedLoop, Gains, PoleFactors};
use comzmp_core::region::{StableRegion as CoreRegion, default_box};
use comzmp_io::phase_csv::Locus;
use comzmp_io::region_file::RegionSummary;
use comzmp_report::portrait::{PortraitOptions, portrait_png, portrait_svg};
use num_complex::Complex64;
use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{IntoPyArray, PyArray2, PyReadonlyArrayDyn};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyString};
use rayon::prelude::*;
use std::borrow::Cow;

/// The exact stable region of the saturated controller (paper eqs. 3-8): the states `(x, xd)`
/// that converge to the reference. Give the gains `k1, k2` or the pole factors `poles` (the S2
/// poles are `-omega q1, -omega q2`; a pair of numbers, real or complex conjugate, or text such
/// as "0.76+-0.67i"). `box` is the phase-plane box `((x_min, x_max), (xd_min, xd_max))` in which
/// the region is exact (default: the support centre +- 3 half-widths, xd +- 4 omega half-width);
/// `contains` widens it to the states it is given.
#[pyclass(module = "comzmp", frozen)]
pub struct StableRegion {
    cl: ClosedLoop,
    region: CoreRegion,
}

/// A pole factor from a Python number (real or complex, numpy's included).
fn factor(v: &Bound<'_, PyAny>) -> PyResult<Complex64> {
    let re: f64 = v.getattr("real")?.extract()?;
    let im: f64 = v.getattr("imag")?.extract()?;
    Ok(Complex64::new(re, im))
}

fn pole_factors(poles: &Bound<'_, PyAny>) -> PyResult<PoleFactors> {
    let bad = |e: String| errors::setting(format!("poles: {e}"));
    if let Ok(s) = poles.cast::<PyString>() {
        let text: String = s.extract()?;
        return text.parse::<PoleFactors>().map_err(|e| bad(e.to_string()));
    }
    let items: Vec<Bound<'_, PyAny>> = poles
        .try_iter()
        .and_then(|it| it.collect::<PyResult<Vec<_>>>())
        .map_err(|_| bad("give two numbers (q1, q2) or text such as \"0.2,0.6\"".into()))?;
    let [q1, q2] = items.as_slice() else {
        return Err(bad(format!("give two pole factors, not {}", items.len())));
    };
    let (q1, q2) = (
        factor(q1).map_err(|_| bad("q1 is not a number".into()))?,
        factor(q2).map_err(|_| bad("q2 is not a number".into()))?,
    );
    PoleFactors::new(q1, q2).map_err(|e| bad(e.to_string()))
}

/// A phase-plane box from `((x0, x1), (xd0, xd1))`.
pub fn phase_box(b: Option<((f64, f64), (f64, f64))>, default: PhaseBox) -> PyResult<PhaseBox> {
    let Some((x, xd)) = b else {
        return Ok(default);
    };
    let ok = |r: (f64, f64)| r.0.is_finite() && r.1.is_finite() && r.0 < r.1;
    if !(ok(x) && ok(xd)) {
        return Err(errors::setting(format!(
            "box=({x:?}, {xd:?}): give ((x_min, x_max), (xd_min, xd_max)) with finite min < max (m, m/s)"
        )));
    }
    Ok(PhaseBox { x, xd })
}

/// The scan lines of an area integration, checked (those of `comzmp region --rows`).
fn scan_rows(rows: usize) -> PyResult<usize> {
    if (10..=1_000_000).contains(&rows) {
        Ok(rows)
    } else {
        Err(errors::setting(format!(
            "rows={rows}: give 10 to 1000000 scan lines (2000 fix the share to about 1e-4)"
        )))
    }
}

fn region_error(e: impl std::error::Error) -> PyErr {
    errors::setting(errors::chain(&e))
}

fn polylines<'py>(
    py: Python<'py>,
    lines: &[Vec<[f64; 2]>],
) -> PyResult<Vec<Bound<'py, PyArray2<f64>>>> {
    lines
        .iter()
        .map(|l| crate::arrays::matrix(py, l.as_flattened().to_vec(), l.len(), 2))
        .collect()
}

impl StableRegion {
    /// The region exact in `bx`: this one where `bx` is its box, else one built for `bx`.
    fn region_in(&self, bx: PhaseBox) -> PyResult<Cow<'_, CoreRegion>> {
        if bx == *self.region.domain() {
            Ok(Cow::Borrowed(&self.region))
        } else {
            Ok(Cow::Owned(
                CoreRegion::new(&self.cl, bx).map_err(region_error)?,
            ))
        }
    }
}

#[pymethods]
impl StableRegion {
    #[new]
    #[pyo3(signature = (omega, zmp_min, zmp_max, *, k1 = None, k2 = None, poles = None, reference = 0.0, r#box = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        omega: f64,
        zmp_min: f64,
        zmp_max: f64,
        k1: Option<f64>,
        k2: Option<f64>,
        poles: Option<&Bound<'_, PyAny>>,
        reference: f64,
        r#box: Option<((f64, f64), (f64, f64))>,
    ) -> PyResult<Self> {
        if !(omega.is_finite() && omega > 0.0) {
            return Err(errors::setting(format!(
                "omega={omega}: give a positive number (1/s); for a COM height z use sqrt(9.8/z), e.g. 3.13"
            )));
        }
        if !(zmp_min.is_finite() && zmp_max.is_finite() && zmp_min < zmp_max) {
            return Err(errors::setting(format!(
                "zmp_min={zmp_min} must be smaller than zmp_max={zmp_max} (positions of the support edges, m)"
            )));
        }
        let gains = match (poles, k1, k2) {
            (Some(p), None, None) => pole_factors(p)?.to_gains(omega),
            (None, Some(k1), Some(k2)) => Gains { k1, k2 },
            _ => {
                return Err(errors::setting(
                    "give either k1= and k2= (gains) or poles=(q1, q2) (pole factors), not both",
                ));
            }
        };
        let cl = ClosedLoop::from_parts(omega, zmp_min, zmp_max, gains, reference)
            .map_err(region_error)?;
        let domain = phase_box(r#box, default_box(&cl))?;
        let region = py
            .detach(|| CoreRegion::new(&cl, domain))
            .map_err(region_error)?;
        Ok(Self { cl, region })
    }

    /// Membership, elementwise: True where the state `(x, xd)` (m, m/s) converges to the reference.
    /// `x` and `xd` broadcast (numpy's rules); a scalar pair gives a bool, arrays a bool array.
    /// NaN states are not stable.
    fn contains<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        xd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let np = py.import("numpy")?;
        let pair = np.call_method1("broadcast_arrays", (x, xd))?;
        // The broadcast shape (0-d for two numbers), then the values as flat contiguous f64.
        let shape: Vec<usize> = pair.get_item(0)?.getattr("shape")?.extract()?;
        let as_f64 = |a: Bound<'py, PyAny>| -> PyResult<PyReadonlyArrayDyn<'py, f64>> {
            np.call_method1("ascontiguousarray", (a, "float64"))?
                .call_method1("reshape", (-1,))?
                .extract()
                .map_err(|_| errors::setting("contains: x and xd must be real numbers"))
        };
        let xs = as_f64(pair.get_item(0)?)?;
        let xds = as_f64(pair.get_item(1)?)?;
        let (sx, sxd) = (xs.as_slice()?, xds.as_slice()?);
        // The region must be exact for every state: where one lies outside its box, the box grows
        // to hold them all, with the margin of `comzmp region --classify` (PhaseBox::around).
        let states = || sx.iter().zip(sxd).map(|(&a, &b)| [a, b]);
        let own = *self.region.domain();
        let outside = states().any(|p| p[0].is_finite() && p[1].is_finite() && !own.contains(p));
        let domain = match PhaseBox::around(states()) {
            Some(around) if outside => own.union(&around),
            _ => own,
        };
        let region = py.detach(|| self.region_in(domain))?;
        let region = region.as_ref();
        // Chunks are copied (with the GIL held) into reused buffers and classified with it
        // released: another Python thread may write into the caller's arrays meanwhile, and
        // copying everything at once costs more than the classification (fresh pages).
        const CHUNK: usize = 1 << 17;
        let mut out: Vec<bool> = Vec::with_capacity(sx.len());
        let (mut bx, mut bxd) = (Vec::with_capacity(CHUNK), Vec::with_capacity(CHUNK));
        for (cx, cxd) in sx.chunks(CHUNK).zip(sxd.chunks(CHUNK)) {
            bx.clear();
            bx.extend_from_slice(cx);
            bxd.clear();
            bxd.extend_from_slice(cxd);
            py.detach(|| {
                out.par_extend(
                    bx.par_iter()
                        .zip(bxd.par_iter())
                        .with_min_len(4096)
                        .map(|(&a, &b)| region.contains([a, b])),
                )
            });
        }
        if shape.is_empty() {
            return Ok(
                pyo3::types::PyBool::new(py, out.first().copied().unwrap_or(false))
                    .to_owned()
                    .into_any(),
            );
        }
        let arr = ArrayD::from_shape_vec(IxDyn(&shape), out)
            .map_err(|e| errors::data(format!("contains: {e}")))?;
        Ok(arr.into_pyarray(py).into_any())
    }

    /// The region's boundary inside `box` (default: the region's box): a dict of lists of `(n, 2)`
    /// arrays of `(x, xd)`: `manifold_max`, `manifold_min` (the saddles' stable manifolds) and
    /// `strip_max`, `strip_min` (the capture strip's edges).
    #[pyo3(signature = (r#box = None))]
    fn boundary<'py>(
        &self,
        py: Python<'py>,
        r#box: Option<((f64, f64), (f64, f64))>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let bx = phase_box(r#box, *self.region.domain())?;
        let d = PyDict::new(py);
        for key in ["manifold_max", "manifold_min", "strip_max", "strip_min"] {
            d.set_item(key, pyo3::types::PyList::empty(py))?;
        }
        for (prefix, lines) in [
            ("manifold", self.region.boundary_in(&bx)),
            ("strip", self.region.strip_edges(&bx)),
        ] {
            for (edge, l) in lines {
                d.set_item(format!("{prefix}_{}", edge.label()), polylines(py, &l)?)?;
            }
        }
        Ok(d)
    }

    /// Stable area, capture-strip area and their ratio inside `box` (default: the region's box),
    /// by `rows` exact scan lines: a dict `stable_area`, `strip_area` (m^2/s), `strip_share`.
    #[pyo3(signature = (r#box = None, rows = 2000))]
    fn share<'py>(
        &self,
        py: Python<'py>,
        r#box: Option<((f64, f64), (f64, f64))>,
        rows: usize,
    ) -> PyResult<Bound<'py, PyDict>> {
        let bx = phase_box(r#box, *self.region.domain())?;
        let rows = scan_rows(rows)?;
        let s = py.detach(|| self.region.area_share(&bx, rows));
        let d = PyDict::new(py);
        d.set_item("stable_area", s.stable_area)?;
        d.set_item("strip_area", s.strip_area)?;
        d.set_item("strip_share", s.strip_share)?;
        Ok(d)
    }

    /// What `comzmp region --json` prints for this region and `box`, as JSON text.
    #[pyo3(signature = (r#box = None, rows = 2000))]
    fn summary_json(
        &self,
        r#box: Option<((f64, f64), (f64, f64))>,
        rows: usize,
    ) -> PyResult<String> {
        let bx = phase_box(r#box, *self.region.domain())?;
        let region = self.region_in(bx)?;
        let share = region.area_share(&bx, scan_rows(rows)?);
        Ok(RegionSummary::new(&self.cl, &region, &bx, &share).to_json_string())
    }

    /// The phase portrait (regions, switching lines, manifolds, streamlines, optional loci) as
    /// SVG text or PNG bytes (`format`). `loci` is a list of `(label, trial, points)` with points an
    /// `(n, 2)` array of `(x, xd)`.
    #[pyo3(signature = (loci = Vec::new(), r#box = None, title = None, width = 900, height = 760, streamlines = true, format = "svg"))]
    #[allow(clippy::too_many_arguments)]
    fn portrait<'py>(
        &self,
        py: Python<'py>,
        loci: Vec<(String, String, Vec<[f64; 2]>)>,
        r#box: Option<((f64, f64), (f64, f64))>,
        title: Option<String>,
        width: u32,
        height: u32,
        streamlines: bool,
        format: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        if !(200..=8000).contains(&width) || !(200..=8000).contains(&height) {
            return Err(errors::setting(format!(
                "width={width}, height={height}: give pixels between 200 and 8000"
            )));
        }
        let bx = phase_box(r#box, *self.region.domain())?;
        let loci: Vec<Locus> = loci
            .into_iter()
            .map(|(label, trial, points)| Locus {
                label,
                trial,
                points,
            })
            .collect();
        let png = match format {
            "svg" => false,
            "png" => true,
            other => {
                return Err(errors::setting(format!(
                    "format={other:?}: use \"svg\" or \"png\""
                )));
            }
        };
        let bytes = py.detach(|| -> PyResult<Vec<u8>> {
            let region = self.region_in(bx)?;
            let mut opts = PortraitOptions::new(bx);
            opts.width_px = width;
            opts.height_px = height;
            opts.title = title;
            opts.streamlines = streamlines;
            opts.strip_share = Some(region.area_share(&bx, 1000).strip_share);
            let out = if png {
                portrait_png(&region, &loci, &opts)
            } else {
                portrait_svg(&region, &loci, &opts).map(String::into_bytes)
            };
            out.map_err(region_error)
        })?;
        if png {
            Ok(PyBytes::new(py, &bytes).into_any())
        } else {
            Ok(PyString::new(py, &String::from_utf8_lossy(&bytes)).into_any())
        }
    }

    /// omega (1/s).
    #[getter]
    fn omega(&self) -> f64 {
        self.cl.omega()
    }
    /// Lower support limit (m).
    #[getter]
    fn zmp_min(&self) -> f64 {
        self.cl.support().zmp_min()
    }
    /// Upper support limit (m).
    #[getter]
    fn zmp_max(&self) -> f64 {
        self.cl.support().zmp_max()
    }
    /// Position gain k1.
    #[getter]
    fn k1(&self) -> f64 {
        self.cl.gains().k1
    }
    /// Velocity gain k2 (s).
    #[getter]
    fn k2(&self) -> f64 {
        self.cl.gains().k2
    }
    /// The reference dx (m).
    #[getter]
    fn reference(&self) -> f64 {
        self.cl.reference()
    }
    /// The pole factors (q1, q2) as complex numbers: the S2 poles are -omega q1, -omega q2.
    #[getter]
    fn poles(&self) -> ((f64, f64), (f64, f64)) {
        let p = self.cl.poles();
        ((p.q1.re, p.q1.im), (p.q2.re, p.q2.im))
    }
    /// "bounded", "full-strip" or "degenerate".
    #[getter]
    fn kind(&self) -> &'static str {
        self.region.kind().label()
    }
    /// Why the region is degenerate (None otherwise).
    #[getter]
    fn reason(&self) -> Option<String> {
        match self.region.kind() {
            comzmp_core::region::RegionKind::Degenerate { reason } => Some(reason.clone()),
            _ => None,
        }
    }
    /// The box `((x_min, x_max), (xd_min, xd_max))` in which the region is exact.
    #[getter]
    fn r#box(&self) -> ((f64, f64), (f64, f64)) {
        let d = self.region.domain();
        (d.x, d.xd)
    }
}
