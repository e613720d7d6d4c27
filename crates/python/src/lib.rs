//! The extension module of the `terrawatt` Python package (`terrawatt._terrawatt`): the Rust
//! libraries on numpy arrays. The package's `__init__.py` converts the inputs (dtype, shape) and
//! documents the API; here each call checks its values, releases the GIL for the work
//! (`Python::detach`) and turns every error into a Python exception carrying the Rust message:
//! `FileNotFoundError`/`PermissionError`/`OSError` when a file could not be read, `ValueError`
//! for every other bad value. docs/python.md is the user's page.

use std::path::PathBuf;

use anyhow::{Context, Result, anyhow, bail};
use numpy::ndarray::{Array2, ArrayView2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArrayDyn};
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyPermissionError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use terrawatt_energy::{EnergyGrid, Measurement};
use terrawatt_nav::{GpConfig, KernelKind, MapEstimator};
use terrawatt_planners::{Cell, GridGraph};
use terrawatt_terrain::{ClassId, Grid, TerrainMap};

/// An error as the Python exception a user expects: the io error's kind if one is in the
/// chain, else `ValueError`; the message is the whole chain.
fn py_err(e: &anyhow::Error) -> PyErr {
    let message = format!("{e:#}");
    for cause in e.chain() {
        if let Some(io) = cause.downcast_ref::<std::io::Error>() {
            return match io.kind() {
                std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(message),
                std::io::ErrorKind::PermissionDenied => PyPermissionError::new_err(message),
                _ => PyOSError::new_err(message),
            };
        }
    }
    PyValueError::new_err(message)
}

/// Runs `work` without the GIL and converts its error.
fn detached<T: Send>(py: Python<'_>, work: impl FnOnce() -> Result<T> + Send) -> PyResult<T> {
    py.detach(work).map_err(|e| py_err(&e))
}

/// A cell `(x, y)` given as two integers, checked against the map.
fn cell(name: &str, (x, y): (i64, i64), width: usize, height: usize) -> Result<Cell> {
    let inside = |v: i64, n: usize| usize::try_from(v).ok().filter(|&v| v < n);
    match (inside(x, width), inside(y, height)) {
        (Some(x), Some(y)) => Ok(Cell::new(x, y)),
        _ => bail!("{name} = ({x}, {y}) is outside the {width} × {height} map (x in 0..{width}, y in 0..{height})"),
    }
}

fn check_cell_size(cell_size_m: f64) -> Result<()> {
    terrawatt_terrain::check_cell_size(cell_size_m).context("cell_size_m")?;
    Ok(())
}

/// The graph of `plan` and `cost_to_go`: the costs (any strides; one copy into the graph), and
/// with an elevation and a mass the gravity term; NaN heights are nodata, impassable.
fn graph(
    costs: ArrayView2<'_, f64>,
    cell_size_m: f64,
    elevation: Option<(ArrayView2<'_, f64>, f64)>,
) -> Result<GridGraph> {
    check_cell_size(cell_size_m)?;
    let Some((heights, mass_kg)) = elevation else {
        return GridGraph::from_array(costs, cell_size_m).context("costs");
    };
    if heights.dim() != costs.dim() {
        bail!("elevation_m has shape {:?} but costs has {:?}; they must be the same grid", heights.dim(), costs.dim());
    }
    let base = GridGraph::from_array(costs, cell_size_m).context("costs")?;
    let heights = Grid::from_array(heights.to_owned())?;
    let (graph, _nodata) = base.with_elevation_nodata(&heights, mass_kg).context("elevation_m, mass_kg")?;
    Ok(graph)
}

/// A planned path (what `terrawatt plan` prints).
#[pyclass(frozen, module = "terrawatt")]
struct Plan {
    /// The path's energy, J.
    #[pyo3(get)]
    cost_j: f64,
    /// Its length, m.
    #[pyo3(get)]
    length_m: f64,
    cells: Vec<Cell>,
}

#[pymethods]
impl Plan {
    /// The cells from start to goal as an `(k, 2)` int64 array of `(x, y)`.
    #[getter]
    fn cells<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i64>> {
        cells_array(&self.cells).into_pyarray(py)
    }

    fn __repr__(&self) -> String {
        format!("Plan(cost_j={}, length_m={}, cells=<{} cells>)", self.cost_j, self.length_m, self.cells.len())
    }
}

#[allow(clippy::cast_possible_wrap, reason = "cell indices are below the map limit, far below 2^63")]
fn cells_array(cells: &[Cell]) -> Array2<i64> {
    let mut a = Array2::zeros((cells.len(), 2));
    for (mut row, c) in a.rows_mut().into_iter().zip(cells) {
        row[0] = c.x as i64;
        row[1] = c.y as i64;
    }
    a
}

/// The optimal path between two cells (see `terrawatt.plan`).
#[pyfunction]
#[pyo3(signature = (costs, start, goal, cell_size_m, elevation_m, mass_kg, algorithm))]
#[allow(clippy::too_many_arguments, reason = "the Python signature")]
fn plan(
    py: Python<'_>,
    costs: PyReadonlyArray2<'_, f64>,
    start: (i64, i64),
    goal: (i64, i64),
    cell_size_m: f64,
    elevation_m: Option<PyReadonlyArray2<'_, f64>>,
    mass_kg: Option<f64>,
    algorithm: &str,
) -> PyResult<Plan> {
    let costs = costs.as_array();
    let heights = elevation_m.as_ref().map(PyReadonlyArray2::as_array);
    let astar = match algorithm {
        "dijkstra" => false,
        "astar" => true,
        other => return Err(PyValueError::new_err(format!("algorithm must be 'dijkstra' or 'astar', got {other:?}"))),
    };
    detached(py, move || {
        let (h, w) = costs.dim();
        let (s, g) = (cell("start", start, w, h)?, cell("goal", goal, w, h)?);
        let graph = graph(costs, cell_size_m, elevation_pair(heights, mass_kg)?)?;
        let path =
            if astar { terrawatt_planners::astar(&graph, s, g) } else { terrawatt_planners::dijkstra(&graph, s, g) }?;
        if !(path.cost_j.is_finite() && path.length_m.is_finite()) {
            bail!("the path's energy or length is not finite (costs or cell size too large)");
        }
        Ok(Plan { cost_j: path.cost_j, length_m: path.length_m, cells: path.cells })
    })
}

fn elevation_pair(
    heights: Option<ArrayView2<'_, f64>>,
    mass_kg: Option<f64>,
) -> Result<Option<(ArrayView2<'_, f64>, f64)>> {
    match (heights, mass_kg) {
        (Some(h), Some(m)) => Ok(Some((h, m))),
        (None, None) => Ok(None),
        (Some(_), None) => bail!("elevation_m needs mass_kg (the gravity term is m·g·Δh)"),
        (None, Some(_)) => bail!("mass_kg needs elevation_m"),
    }
}

/// The energy of the optimal path from every cell to `goal` (see `terrawatt.cost_to_go`).
#[pyfunction]
#[pyo3(signature = (costs, goal, cell_size_m, elevation_m, mass_kg))]
fn cost_to_go<'py>(
    py: Python<'py>,
    costs: PyReadonlyArray2<'py, f64>,
    goal: (i64, i64),
    cell_size_m: f64,
    elevation_m: Option<PyReadonlyArray2<'py, f64>>,
    mass_kg: Option<f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let costs = costs.as_array();
    let heights = elevation_m.as_ref().map(PyReadonlyArray2::as_array);
    let field = detached(py, move || {
        let (h, w) = costs.dim();
        let g = cell("goal", goal, w, h)?;
        let graph = graph(costs, cell_size_m, elevation_pair(heights, mass_kg)?)?;
        let field = terrawatt_planners::cost_to_go(&graph, g)?;
        Ok(field.view().to_owned())
    })?;
    Ok(field.into_pyarray(py))
}

/// A class map from an integer array (any integer dtype, converted by the package), each value a
/// class id in 0..=65535.
fn class_grid(classes: &PyReadonlyArrayDyn<'_, i64>) -> Result<Grid<ClassId>> {
    let a = classes.as_array();
    let shape = a.shape();
    if shape.len() != 2 {
        bail!("classes must be a 2-D array, got shape {shape:?}");
    }
    let (h, w) = (shape[0], shape[1]);
    if h == 0 || w == 0 {
        bail!("classes is empty (shape {shape:?})");
    }
    let mut ids = Vec::with_capacity(h * w);
    for ((i, v), _) in a.indexed_iter().zip(0..) {
        let id = u16::try_from(*v)
            .map_err(|_| anyhow!("classes[{}, {}] = {v} is not a class id (0..=65535)", i[0], i[1]))?;
        ids.push(ClassId(id));
    }
    Ok(Grid::from_vec(w, h, ids)?)
}

/// The GP configuration from a RON file path or a JSON text of the same fields (the package
/// turns a dict into JSON).
fn gp_config(config: &str, is_path: bool) -> Result<GpConfig> {
    if is_path {
        let text = std::fs::read_to_string(config).with_context(|| format!("cannot read the GP config {config}"))?;
        return GpConfig::from_ron_str(&text).with_context(|| format!("in the GP config {config}"));
    }
    let c: GpConfig = serde_json::from_str(config).context("config")?;
    c.validate().context("config")?;
    Ok(c)
}

/// The per-class GP over a class map (see `terrawatt.EnergyGP`).
#[pyclass(module = "terrawatt")]
struct EnergyGP {
    map: TerrainMap,
    config: GpConfig,
    estimator: MapEstimator,
    n: usize,
    /// Measurements per GP (per class, or in all for DistanceOnly) so far.
    counts: std::collections::BTreeMap<u16, usize>,
    /// The most measurements one GP takes (the CLI's `--max-gp-measurements`).
    max_per_gp: usize,
}

#[pymethods]
impl EnergyGP {
    #[new]
    #[pyo3(signature = (classes, config, is_path, cell_size_m, max_measurements_per_class))]
    fn new(
        classes: PyReadonlyArrayDyn<'_, i64>,
        config: &str,
        is_path: bool,
        cell_size_m: f64,
        max_measurements_per_class: usize,
    ) -> PyResult<Self> {
        let build = || -> Result<Self> {
            check_cell_size(cell_size_m)?;
            let config = gp_config(config, is_path)?;
            let map = TerrainMap::new(class_grid(&classes)?, cell_size_m)?;
            let estimator = MapEstimator::new(&map, &config)?;
            let max_per_gp = max_measurements_per_class.min(terrawatt_gp::MAX_MEASUREMENTS);
            Ok(Self { map, config, estimator, n: 0, counts: Default::default(), max_per_gp })
        };
        build().map_err(|e| py_err(&e))
    }

    /// Adds measurements at cells `(x[i], y[i])` with energies in J/m.
    fn add(
        &mut self,
        py: Python<'_>,
        x: PyReadonlyArray1<'_, i64>,
        y: PyReadonlyArray1<'_, i64>,
        energy: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<()> {
        let (x, y, e) = (x.as_array(), y.as_array(), energy.as_array());
        let (w, h) = (self.map.width(), self.map.height());
        let mut batch = Vec::with_capacity(e.len());
        let checked = (|| -> Result<()> {
            if x.len() != e.len() || y.len() != e.len() {
                bail!("x, y and energy must have one length, got {}, {} and {}", x.len(), y.len(), e.len());
            }
            for (i, ((&xi, &yi), &ei)) in x.iter().zip(&y).zip(&e).enumerate() {
                let c = cell(&format!("(x[{i}], y[{i}])"), (xi, yi), w, h)?;
                if !ei.is_finite() {
                    bail!("energy[{i}] = {ei} is not a finite number of J/m");
                }
                batch.push(Measurement { cell: c, energy_j_per_m: ei });
            }
            Ok(())
        })();
        checked.map_err(|e| py_err(&e))?;
        if batch.is_empty() {
            return Ok(());
        }
        // The exact GP's memory is O(n²) and a batch append O(n²): one GP holds at most
        // `max_measurements_per_class` (the CLI's --max-gp-measurements, default 10 000).
        let mut counts = self.counts.clone();
        let per_class = self.config.kernel == KernelKind::PerClass;
        let exact = self.config.approximation == terrawatt_nav::Approximation::Exact;
        for m in batch.iter().filter(|_| exact) {
            let key = if per_class { self.map.classes()[m.cell].0 } else { 0 };
            let n = counts.entry(key).or_insert(0);
            *n += 1;
            if *n > self.max_per_gp {
                let whose = if per_class { format!("class {key}") } else { "the distance-only GP".to_owned() };
                return Err(PyValueError::new_err(format!(
                    "{whose} would hold more than max_measurements_per_class = {} measurements (its factor grows with the square, its updates with the cube); raise the limit to go on",
                    self.max_per_gp
                )));
            }
        }
        // Every value was checked above, and the estimator's models prepare every class's update
        // before writing any, so a failed add leaves the GP as it was.
        let n = batch.len();
        let estimator = &mut self.estimator;
        detached(py, move || Ok(estimator.add(&batch)?))?;
        self.n += n;
        self.counts = counts;
        Ok(())
    }

    /// The posterior mean (and, with `return_std`, the standard deviation of the latent energy)
    /// at every cell, shaped like the map.
    #[pyo3(signature = (return_std))]
    fn predict<'py>(&self, py: Python<'py>, return_std: bool) -> PyResult<Py<PyAny>> {
        let estimator = &self.estimator;
        if return_std {
            let p = detached(py, move || Ok(estimator.posterior()?))?;
            let mean = p.mean.into_array().into_pyarray(py);
            let std = p.variance.map(|v| v.max(0.0).sqrt()).into_array().into_pyarray(py);
            Ok((mean, std).into_pyobject(py)?.into_any().unbind())
        } else {
            let mean = detached(py, move || Ok(estimator.mean()?))?;
            Ok(mean.into_array().into_pyarray(py).into_any().unbind())
        }
    }

    /// The log marginal likelihood of the measurements (summed over the classes' GPs).
    fn log_marginal_likelihood(&self) -> f64 {
        self.estimator.log_marginal_likelihood()
    }

    /// The mean and std (J) of a path's energy through the posterior covariance.
    fn path_energy(&self, py: Python<'_>, cells: PyReadonlyArray2<'_, i64>) -> PyResult<(f64, f64)> {
        let cells = cells.as_array();
        let (w, h) = (self.map.width(), self.map.height());
        let estimator = &self.estimator;
        detached(py, move || {
            if cells.ncols() != 2 {
                bail!("cells must be an (k, 2) array of (x, y), got shape {:?}", cells.dim());
            }
            let cs = cells
                .rows()
                .into_iter()
                .enumerate()
                .map(|(i, r)| cell(&format!("cells[{i}]"), (r[0], r[1]), w, h))
                .collect::<Result<Vec<_>>>()?;
            let e = estimator.path_energy(&cs)?;
            Ok((e.mean_j, e.std_j))
        })
    }

    /// Measurements added so far.
    #[getter]
    fn n_measurements(&self) -> usize {
        self.n
    }

    /// "PerClass" or "DistanceOnly".
    #[getter]
    fn kernel(&self) -> &'static str {
        match self.config.kernel {
            KernelKind::PerClass => "PerClass",
            KernelKind::DistanceOnly => "DistanceOnly",
        }
    }

    /// The map's shape `(rows, columns)`.
    #[getter]
    fn shape(&self) -> (usize, usize) {
        (self.map.height(), self.map.width())
    }

    fn __repr__(&self) -> String {
        format!("EnergyGP(kernel={}, shape={:?}, n_measurements={})", self.kernel(), self.shape(), self.n)
    }
}

/// A class map file (CSV, .npy/.npz, PNG with an optional palette CSV, ROS map YAML) as uint16.
#[pyfunction]
#[pyo3(signature = (path, palette, cell_size_m))]
fn read_class_map<'py>(
    py: Python<'py>,
    path: PathBuf,
    palette: Option<PathBuf>,
    cell_size_m: f64,
) -> PyResult<Bound<'py, PyArray2<u16>>> {
    let grid = detached(py, move || {
        if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("yaml") || e.eq_ignore_ascii_case("yml")) {
            let ros = terrawatt_terrain::read_ros_map(&path)?;
            if (ros.resolution_m - cell_size_m).abs() > 1e-9 * cell_size_m {
                bail!(
                    "{}: the ROS map's resolution is {} m/pixel but cell_size_m is {cell_size_m}",
                    path.display(),
                    ros.resolution_m
                );
            }
            return Ok(ros.classes);
        }
        let palette = palette.as_deref().map(terrawatt_terrain::Palette::read).transpose().context("palette")?;
        Ok(terrawatt_terrain::read_class_map(&path, palette.as_ref())?)
    })?;
    Ok(grid.into_array().mapv(|c| c.0).into_pyarray(py))
}

/// An elevation file (CSV, .npy/.npz, GeoTIFF) in metres, NaN at nodata cells.
#[pyfunction]
fn read_elevation(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyArray2<f64>>> {
    let e = detached(py, move || Ok(terrawatt_terrain::read_elevation(&path)?))?;
    Ok(e.grid.into_array().into_pyarray(py))
}

/// An energy grid file (CSV, .npy/.npz) in J/m, `inf` where impassable.
#[pyfunction]
fn read_energy(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyArray2<f64>>> {
    let g = detached(py, move || Ok(EnergyGrid::read(&path)?))?;
    Ok(g.grid().clone().into_array().into_pyarray(py))
}

/// A robot log to per-cell measurements (see `terrawatt.measure`).
#[pyfunction]
#[pyo3(signature = (samples, path, classes, cell_size_m, elevation_m, mass_kg, drivetrain_efficiency, max_gap_s, min_distance_m))]
#[allow(clippy::too_many_arguments, reason = "the Python signature")]
fn measure<'py>(
    py: Python<'py>,
    samples: Option<PyReadonlyArray2<'py, f64>>,
    path: Option<PathBuf>,
    classes: PyReadonlyArrayDyn<'py, i64>,
    cell_size_m: f64,
    elevation_m: Option<PyReadonlyArray2<'py, f64>>,
    mass_kg: Option<f64>,
    drivetrain_efficiency: f64,
    max_gap_s: f64,
    min_distance_m: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    use terrawatt_energy::telemetry::{Gravity, TelemetryOptions, measurements_from_telemetry, read_telemetry_csv};
    let grid = class_grid(&classes).map_err(|e| py_err(&e))?;
    let rows = samples.as_ref().map(PyReadonlyArray2::as_array);
    let heights = elevation_m.as_ref().map(PyReadonlyArray2::as_array);
    let m = detached(py, move || {
        check_cell_size(cell_size_m)?;
        if !(max_gap_s.is_finite() && max_gap_s > 0.0) {
            bail!("max_gap_s must be a positive number of seconds, got {max_gap_s}");
        }
        let min_distance_m = min_distance_m.unwrap_or(0.1 * cell_size_m);
        if !(min_distance_m.is_finite() && min_distance_m >= 0.0) {
            bail!("min_distance_m must be a number of metres >= 0, got {min_distance_m}");
        }
        let samples = match (rows, &path) {
            (Some(a), _) => {
                if a.ncols() != 5 {
                    bail!(
                        "telemetry must be an (n, 5) array of t_s, x_m, y_m, voltage_v, current_a, got shape {:?}",
                        a.dim()
                    );
                }
                terrawatt_energy::telemetry::samples_from_rows(
                    a.rows().into_iter().map(|r| [r[0], r[1], r[2], r[3], r[4]]),
                )
                .context("telemetry")?
            }
            (None, Some(p)) => read_telemetry_csv(p)?,
            (None, None) => bail!("telemetry is missing"),
        };
        let heights = match elevation_pair(heights, mass_kg)? {
            Some((h, mass)) => {
                if !(mass.is_finite() && mass > 0.0) {
                    bail!("mass_kg must be a positive number of kilograms, got {mass}");
                }
                if !(drivetrain_efficiency > 0.0 && drivetrain_efficiency <= 1.0) {
                    bail!("drivetrain_efficiency must be in (0, 1], got {drivetrain_efficiency}");
                }
                if h.dim() != (grid.height(), grid.width()) {
                    bail!("elevation_m has shape {:?} but classes has {:?}", h.dim(), (grid.height(), grid.width()));
                }
                if let Some(((y, x), _)) = h.indexed_iter().find(|(_, v)| !v.is_finite()) {
                    bail!("elevation_m[{y}, {x}] has no height: the gravity correction needs one at every cell");
                }
                Some((Grid::from_array(h.to_owned())?, mass))
            }
            None => None,
        };
        let opts = TelemetryOptions {
            cell_size_m,
            width: grid.width(),
            height: grid.height(),
            max_gap_s,
            min_distance_m,
            gravity: heights.as_ref().map(|(h, mass)| Gravity {
                elevation_m: h,
                mass_kg: *mass,
                drivetrain_efficiency,
            }),
        };
        let m = measurements_from_telemetry(&samples, &opts)?;
        if let Some(bad) = m.measurements.iter().find(|me| !me.energy_j_per_m.is_finite()) {
            bail!("the measurement of cell {} is not finite; the log's values are out of range", bad.cell);
        }
        Ok(m)
    })?;
    let out = PyDict::new(py);
    let cells: Vec<Cell> = m.measurements.iter().map(|me| me.cell).collect();
    let xy = cells_array(&cells);
    out.set_item("x", xy.column(0).to_owned().into_pyarray(py))?;
    out.set_item("y", xy.column(1).to_owned().into_pyarray(py))?;
    let energy: Vec<f64> = m.measurements.iter().map(|me| me.energy_j_per_m).collect();
    out.set_item("energy_j_per_m", PyArray1::from_vec(py, energy))?;
    out.set_item("distance_m", PyArray1::from_vec(py, m.visit_distances_m))?;
    out.set_item("idle_energy_j", m.idle_energy_j)?;
    out.set_item("outside_energy_j", m.outside_energy_j)?;
    Ok(out)
}

/// One episode of the online loop.
#[pyclass(frozen, module = "terrawatt")]
struct Episode {
    /// The method's name.
    #[pyo3(get)]
    method: String,
    /// Ground-truth energy of the driven trajectory, J.
    #[pyo3(get)]
    energy_j: f64,
    /// Driven length, m.
    #[pyo3(get)]
    length_m: f64,
    /// Plans made.
    #[pyo3(get)]
    replans: usize,
    /// Distinct cells measured.
    #[pyo3(get)]
    measured_cells: usize,
    cells: Vec<Cell>,
}

#[pymethods]
impl Episode {
    /// The driven cells as an `(k, 2)` int64 array of `(x, y)`.
    #[getter]
    fn cells<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i64>> {
        cells_array(&self.cells).into_pyarray(py)
    }

    fn __repr__(&self) -> String {
        format!(
            "Episode(method={:?}, energy_j={}, length_m={}, replans={}, measured_cells={})",
            self.method, self.energy_j, self.length_m, self.replans, self.measured_cells
        )
    }
}

/// A scenario file (RON, docs/interfaces.md).
#[pyclass(frozen, module = "terrawatt")]
struct Scenario {
    inner: terrawatt_experiments::Scenario,
}

#[pymethods]
impl Scenario {
    /// Loads and checks a scenario file.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        detached(py, move || Ok(Self { inner: terrawatt_experiments::Scenario::load(&path)? }))
    }

    /// Runs one method ("ours", "shortest", "local", "optimal") or "all" through the online loop.
    fn run(&self, py: Python<'_>, method: &str) -> PyResult<Vec<Episode>> {
        use terrawatt_experiments::Method;
        let methods: Vec<Method> = if method == "all" {
            Method::ALL.to_vec()
        } else {
            vec![Method::parse(method).ok_or_else(|| {
                PyValueError::new_err(format!(
                    "method must be one of ours, shortest, local, optimal, all; got {method:?}"
                ))
            })?]
        };
        let s = &self.inner;
        detached(py, move || {
            methods
                .into_iter()
                .map(|m| {
                    let e = s.run(m, terrawatt_experiments::Snapshots::Skip)?;
                    Ok(Episode {
                        method: m.name().to_owned(),
                        energy_j: e.energy_j,
                        length_m: e.length_m,
                        replans: e.replans,
                        measured_cells: e.measured_cells,
                        cells: e.cells,
                    })
                })
                .collect()
        })
    }

    /// The scenario's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.file.name.clone()
    }
}

/// A study's per-episode rows as columns (see `terrawatt.study`).
#[pyfunction]
#[pyo3(signature = (preset, start, end, shard, size, data_dir))]
#[allow(clippy::too_many_arguments, reason = "the Python signature")]
fn study<'py>(
    py: Python<'py>,
    preset: &str,
    start: u64,
    end: u64,
    shard: Option<(u64, u64)>,
    size: Option<usize>,
    data_dir: Option<PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    use terrawatt_experiments::{SeedRange, Shard};
    use terrawatt_studies::study::{merge_rows, preset as find, run_study};
    let preset = preset.to_owned();
    let rows = detached(py, move || {
        let p = find(&preset).context("preset")?;
        let range = SeedRange::new(start, end).context("seeds")?;
        let shard = shard.map(|(k, n)| Shard::new(k, n)).transpose().context("shard")?;
        let size = size.unwrap_or(p.size);
        if size < 8 {
            bail!("size must be at least 8 cells, got {size}");
        }
        let cells = (size as u64).saturating_mul(size as u64);
        if cells > terrawatt_terrain::limits::max_cells() {
            bail!("size {size} gives {cells} cells, more than the limit {}", terrawatt_terrain::limits::max_cells());
        }
        let real = if p.family == terrawatt_studies::families::Family::Borealtc {
            let dir = terrawatt_borealtc::data_dir(data_dir.as_deref()).context("data_dir")?;
            Some(terrawatt_borealtc::load_study_series(&dir).with_context(|| format!("data_dir {}", dir.display()))?)
        } else {
            None
        };
        merge_rows(run_study(p, &range.seeds(shard), size, real.as_deref(), &|| {})?)
    })?;
    let out = PyDict::new(py);
    let strings = |f: fn(&terrawatt_studies::study::EpisodeRow) -> &str| -> Vec<String> {
        rows.iter().map(|r| f(r).to_owned()).collect()
    };
    out.set_item("preset", strings(|r| &r.preset))?;
    out.set_item("family", strings(|r| &r.family))?;
    out.set_item("seed", PyArray1::from_iter(py, rows.iter().map(|r| r.seed)))?;
    out.set_item("size", PyArray1::from_iter(py, rows.iter().map(|r| r.size)))?;
    out.set_item("method", strings(|r| &r.method))?;
    out.set_item("energy_j", PyArray1::from_iter(py, rows.iter().map(|r| r.energy_j)))?;
    out.set_item("optimal_j", PyArray1::from_iter(py, rows.iter().map(|r| r.optimal_j)))?;
    out.set_item("ratio", PyArray1::from_iter(py, rows.iter().map(|r| r.ratio)))?;
    out.set_item("length_m", PyArray1::from_iter(py, rows.iter().map(|r| r.length_m)))?;
    out.set_item("replans", PyArray1::from_iter(py, rows.iter().map(|r| r.replans)))?;
    out.set_item("measured_cells", PyArray1::from_iter(py, rows.iter().map(|r| r.measured_cells)))?;
    Ok(out)
}

/// The most cells a file reader accepts (`--max-cells` of the command line).
#[pyfunction]
fn max_cells() -> u64 {
    terrawatt_terrain::limits::max_cells()
}

/// Sets the most cells a file reader accepts, for the whole process.
#[pyfunction]
fn set_max_cells(n: u64) -> PyResult<()> {
    if n == 0 {
        return Err(PyValueError::new_err("max_cells must be at least 1"));
    }
    terrawatt_terrain::limits::set_max_cells(n);
    Ok(())
}

/// The study presets' names, in the preset file's order.
#[pyfunction]
fn study_presets() -> PyResult<Vec<String>> {
    let all = terrawatt_studies::study::presets().map_err(|e| py_err(&e))?;
    Ok(all.iter().map(|p| p.name.clone()).collect())
}

/// The extension module.
#[pymodule]
fn _terrawatt(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(plan, m)?)?;
    m.add_function(wrap_pyfunction!(cost_to_go, m)?)?;
    m.add_function(wrap_pyfunction!(read_class_map, m)?)?;
    m.add_function(wrap_pyfunction!(read_elevation, m)?)?;
    m.add_function(wrap_pyfunction!(read_energy, m)?)?;
    m.add_function(wrap_pyfunction!(measure, m)?)?;
    m.add_function(wrap_pyfunction!(study, m)?)?;
    m.add_function(wrap_pyfunction!(study_presets, m)?)?;
    m.add_function(wrap_pyfunction!(max_cells, m)?)?;
    m.add_function(wrap_pyfunction!(set_max_cells, m)?)?;
    m.add_class::<Plan>()?;
    m.add_class::<EnergyGP>()?;
    m.add_class::<Episode>()?;
    m.add_class::<Scenario>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
