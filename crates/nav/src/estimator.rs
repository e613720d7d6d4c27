//! The GP energy-map estimator over a terrain map.

use crate::NavError;
use crate::normal::normal_quantile;
use terrawatt_energy::Measurement;
use terrawatt_gp::{ClassBlockGp, Point, ReducedRankBlockGp};
use terrawatt_terrain::{Cell, Grid, TerrainMap, cell_centre_m};

use crate::{Approximation, GpConfig, KernelKind};

/// The posterior over every cell: mean (J/m) and latent variance ((J/m)²).
#[derive(Debug, Clone, PartialEq)]
pub struct MapEstimate {
    /// Posterior mean per cell, J/m.
    pub mean: Grid<f64>,
    /// Posterior latent variance per cell, (J/m)².
    pub variance: Grid<f64>,
}

/// The per-class (or distance-only) GP over a map's cells, updated with measurements in
/// batches (the factor is extended, never recomputed).
#[derive(Debug, Clone)]
pub struct MapEstimator {
    width: usize,
    height: usize,
    cell_size_m: f64,
    /// GP label of every cell, row-major: the class id (PerClass) or 0 (DistanceOnly), with
    /// where each label's cells lie (for the lattice mean and [`MapEstimator::runs_of`]).
    spans: terrawatt_gp::LatticeSpans,
    model: Model,
    /// The last lattice mean, and the generation it is of (see [`MeanCache`]).
    mean_cache: MeanCache,
    /// Which labels' estimates changed when ([`MapEstimator::labels_changed_since`]): what the
    /// mean cache and a graph rewritten in place recompute.
    changes: Changes,
}

/// A count of the changes to the estimate, and the last change of each label that had one.
#[derive(Debug, Clone, Default)]
struct Changes {
    generation: u64,
    label_at: std::collections::BTreeMap<u32, u64>,
}

impl Changes {
    fn changed(&mut self, labels: impl IntoIterator<Item = u32>) {
        self.generation += 1;
        for l in labels {
            self.label_at.insert(l, self.generation);
        }
    }
}

/// The last lattice mean and the generation of the estimate it is of ([`Changes`]).
/// A class's mean depends on its own cells and measurements alone
/// ([`ClassBlockGp::predict_mean_lattice_into`], [`ReducedRankBlockGp::predict_mean_lattice_into`]),
/// so [`MapEstimator::mean`] recomputes only the
/// classes changed since: bit for bit the full computation (tested), a fraction of its work
/// when a batch falls in one or two classes of several.
#[derive(Debug, Default)]
struct MeanCache(std::sync::Mutex<Option<CachedMean>>);

#[derive(Debug, Clone)]
struct CachedMean {
    values: Vec<f64>,
    generation: u64,
}

impl MeanCache {
    fn lock(&self) -> std::sync::MutexGuard<'_, Option<CachedMean>> {
        // A panic while holding it leaves at worst a stale cache: drop it.
        self.0.lock().unwrap_or_else(|poisoned| {
            let mut guard = poisoned.into_inner();
            *guard = None;
            guard
        })
    }
}

impl Clone for MeanCache {
    fn clone(&self) -> Self {
        Self(std::sync::Mutex::new(self.lock().clone()))
    }
}

/// The GP behind an estimator: exact, or reduced-rank ([`Approximation`]).
#[derive(Debug, Clone)]
enum Model {
    Exact(ClassBlockGp),
    ReducedRank(ReducedRankBlockGp),
}

/// A path's energy under the estimate: Gaussian with this mean and standard deviation (J).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathEnergy {
    /// Posterior mean, J.
    pub mean_j: f64,
    /// Posterior standard deviation, J (from the posterior covariance between the path's cells).
    pub std_j: f64,
}

impl PathEnergy {
    /// `P(energy ≤ budget_j)`.
    pub fn probability_within(&self, budget_j: f64) -> f64 {
        if self.std_j == 0.0 {
            return if self.mean_j <= budget_j { 1.0 } else { 0.0 };
        }
        0.5 * libm::erfc(-(budget_j - self.mean_j) / (self.std_j * std::f64::consts::SQRT_2))
    }

    /// The central interval holding `level` of the probability (e.g. 0.9), J.
    pub fn interval(&self, level: f64) -> (f64, f64) {
        let z = normal_quantile(0.5 + 0.5 * level);
        (self.mean_j - z * self.std_j, self.mean_j + z * self.std_j)
    }
}

impl MapEstimator {
    /// An estimator with no measurements: every cell has its class prior.
    pub fn new(map: &TerrainMap, config: &GpConfig) -> Result<Self, NavError> {
        config.validate()?;
        let labels = match config.kernel {
            KernelKind::PerClass => map.classes().as_slice().iter().map(|c| u32::from(c.0)).collect(),
            KernelKind::DistanceOnly => vec![0; map.classes().len()],
        };
        let overrides = match config.kernel {
            KernelKind::PerClass => config.classes.iter().map(|(c, p)| (u32::from(*c), (*p).into())).collect(),
            KernelKind::DistanceOnly => Default::default(),
        };
        let model = match config.approximation {
            Approximation::Exact => {
                Model::Exact(ClassBlockGp::new(config.default.into(), overrides, config.noise_std)?)
            }
            Approximation::ReducedRank { basis_per_axis } => {
                #[allow(clippy::cast_precision_loss, reason = "map sides are far below 2^52")]
                let extent =
                    [[0.0, map.width() as f64 * map.cell_size_m()], [0.0, map.height() as f64 * map.cell_size_m()]];
                let per_axis = basis_per_axis.map(|(x, y)| [x, y]);
                Model::ReducedRank(ReducedRankBlockGp::new(
                    config.default.into(),
                    overrides,
                    config.noise_std,
                    extent,
                    per_axis,
                )?)
            }
        };
        Ok(Self {
            width: map.width(),
            height: map.height(),
            cell_size_m: map.cell_size_m(),
            spans: terrawatt_gp::LatticeSpans::new(map.width(), labels),
            model,
            mean_cache: MeanCache::default(),
            changes: Changes::default(),
        })
    }

    /// A count of the changes made to the estimate so far (batches taken in, hyperparameters
    /// refitted), for [`Self::labels_changed_since`].
    pub fn generation(&self) -> u64 {
        self.changes.generation
    }

    /// The GP labels (the class ids, or 0 for every cell with a distance-only kernel) whose
    /// estimate may have changed after generation `generation` ([`Self::generation`]), in
    /// increasing order: the mean of every other label's cells is what it was then, bit for bit.
    pub fn labels_changed_since(&self, generation: u64) -> Vec<u32> {
        self.changes.label_at.iter().filter(|&(_, &at)| at > generation).map(|(&l, _)| l).collect()
    }

    /// The cells of the given labels as runs `(y, x_start, x_end)` along the rows (`x_end` one
    /// past the last), sorted by row and column.
    pub fn runs_of(&self, labels: &[u32]) -> Vec<(usize, usize, usize)> {
        let mut out: Vec<(usize, usize, usize)> = labels.iter().flat_map(|&l| self.spans.runs(l)).copied().collect();
        out.sort_unstable();
        out
    }

    /// Columns of the map.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Rows of the map.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The underlying exact GP (`None` for a reduced-rank estimator).
    pub fn model(&self) -> Option<&ClassBlockGp> {
        match &self.model {
            Model::Exact(m) => Some(m),
            Model::ReducedRank(_) => None,
        }
    }

    /// The measurement noise std, J/m.
    pub fn noise_std(&self) -> f64 {
        match &self.model {
            Model::Exact(m) => m.noise_std(),
            Model::ReducedRank(m) => m.noise_std(),
        }
    }

    /// The log marginal likelihood of the measurements (summed over the classes' GPs).
    pub fn log_marginal_likelihood(&self) -> f64 {
        match &self.model {
            Model::Exact(m) => m.log_marginal_likelihood(),
            Model::ReducedRank(m) => m.log_marginal_likelihood(),
        }
    }

    /// Measurements taken in.
    pub fn len(&self) -> usize {
        match &self.model {
            Model::Exact(m) => m.len(),
            Model::ReducedRank(m) => m.len(),
        }
    }

    /// Whether no measurement was taken in.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Adds a batch of measurements (each at its cell's centre).
    pub fn add(&mut self, measurements: &[Measurement]) -> Result<(), NavError> {
        let mut points = Vec::with_capacity(measurements.len());
        let mut labels = Vec::with_capacity(measurements.len());
        let mut values = Vec::with_capacity(measurements.len());
        for m in measurements {
            let (x, y) = (m.cell.x, m.cell.y);
            if x >= self.width || y >= self.height {
                return Err(NavError::MeasurementOutside { cell: m.cell, width: self.width, height: self.height });
            }
            points.push(self.centre(m.cell));
            labels.push(self.spans.labels()[y * self.width + x]);
            values.push(m.energy_j_per_m);
        }
        // Marked before the update: a failed batch leaves the GP unchanged, and a stale mark
        // only costs a recomputation.
        self.changes.changed(labels.iter().copied());
        match &mut self.model {
            Model::Exact(m) => m.add(&points, &labels, &values)?,
            Model::ReducedRank(m) => m.add(&points, &labels, &values)?,
        }
        Ok(())
    }

    /// Refits the hyperparameters of every class whose measurement count reached `min_points`
    /// and at least doubled since its last fit (so a class is refitted O(log n) times), by
    /// coordinate ascent of its log marginal likelihood over `grid` ([`terrawatt_gp::fit_hyperparameters`]).
    /// `fitted_at` remembers the counts at the last fits.
    pub fn refit(
        &mut self,
        grid: &terrawatt_gp::FitGrid,
        min_points: usize,
        fitted_at: &mut std::collections::BTreeMap<u32, usize>,
    ) -> Result<(), NavError> {
        let Model::Exact(model) = &mut self.model else {
            return Err(NavError::BadParameter {
                parameter: "fit_hyperparameters",
                what: "used with the exact GP (approximation: Exact); the reduced-rank GP keeps its hyperparameters",
                value: 1.0,
            });
        };
        let labels: Vec<u32> = model.labels().collect();
        for label in labels {
            let Some(class) = model.class(label) else { continue };
            let n = class.len();
            let last = fitted_at.get(&label).copied().unwrap_or(0);
            if n < min_points || n < 2 * last {
                continue;
            }
            let (hyper, _) = terrawatt_gp::fit_hyperparameters(
                class.points(),
                class.values(),
                *class.hyperparameters(),
                model.noise_std(),
                grid,
                3,
            )?;
            self.changes.changed([label]);
            model.set_hyperparameters(label, hyper)?;
            fitted_at.insert(label, n);
        }
        Ok(())
    }

    /// The energy of driving `cells` (consecutive cells, as a planned path) on flat ground
    /// under the estimate: each move `a → b` costs `d·(c_a + c_b)/2` (method.md §2), so the
    /// energy is `Σ_cells w·c` with `w` half the length of the moves into and out of the cell
    /// ([`MapEstimator::path_weights`]), a linear functional of the GP
    /// ([`MapEstimator::weighted_energy`]): its mean and its standard deviation through the
    /// posterior covariance of the path's cells. (The planner's lower clamp of the mean at
    /// 1e-3 J/m is not applied here.)
    pub fn path_energy(&self, cells: &[Cell]) -> Result<PathEnergy, NavError> {
        self.weighted_energy(&self.path_weights(cells)?)
    }

    /// The metres driven in each cell of a path of consecutive cells: half of each move into and
    /// out of it (a cell visited twice adds both visits).
    pub fn path_weights(&self, cells: &[Cell]) -> Result<std::collections::BTreeMap<Cell, f64>, NavError> {
        for &c in cells {
            if c.x >= self.width || c.y >= self.height {
                return Err(NavError::MeasurementOutside { cell: c, width: self.width, height: self.height });
            }
        }
        let mut weights = std::collections::BTreeMap::new();
        for w in cells.windows(2) {
            let (a, b) = (self.centre(w[0]), self.centre(w[1]));
            let d = (a[0] - b[0]).hypot(a[1] - b[1]);
            for c in [w[0], w[1]] {
                *weights.entry(c).or_default() += 0.5 * d;
            }
        }
        Ok(weights)
    }

    /// `Σ wⱼ f(cellⱼ)` under the estimate, for any weights per cell (metres, J per J/m): its mean
    /// and the standard deviation through the posterior covariance of the cells
    /// ([`terrawatt_gp::ClassBlockGp::linear_functional`]; classes independent, so their parts add).
    pub fn weighted_energy(&self, weights: &std::collections::BTreeMap<Cell, f64>) -> Result<PathEnergy, NavError> {
        let mut points = Vec::with_capacity(weights.len());
        let mut labels = Vec::with_capacity(weights.len());
        let mut w = Vec::with_capacity(weights.len());
        // Row-major order, so the sums run in the order of the map's cells.
        let mut entries: Vec<(Cell, f64)> = weights.iter().map(|(&c, &wc)| (c, wc)).collect();
        entries.sort_by_key(|(c, _)| (c.y, c.x));
        for (c, wc) in entries {
            if c.x >= self.width || c.y >= self.height {
                return Err(NavError::MeasurementOutside { cell: c, width: self.width, height: self.height });
            }
            points.push(self.centre(c));
            labels.push(self.spans.labels()[c.y * self.width + c.x]);
            w.push(wc);
        }
        let (mean_j, var) = match &self.model {
            Model::Exact(m) => m.linear_functional(&points, &labels, &w, Some(self.cell_size_m))?,
            Model::ReducedRank(m) => m.linear_functional(&points, &labels, &w)?,
        };
        Ok(PathEnergy { mean_j, std_j: var.max(0.0).sqrt() })
    }

    fn centre(&self, cell: Cell) -> Point {
        cell_centre_m(cell, self.cell_size_m)
    }

    /// Mean and latent variance at every cell (exact: dense, O(n²) per cell for the variance;
    /// reduced-rank: the lattice formula, independent of n).
    pub fn posterior(&self) -> Result<MapEstimate, NavError> {
        let model = match &self.model {
            Model::Exact(m) => m,
            Model::ReducedRank(m) => {
                let (xs, ys) = self.centres();
                let (mean, var) = m.predict_lattice(&xs, &ys, self.spans.labels(), true)?;
                let variance = var.unwrap_or_else(|| unreachable!("asked for the variance"));
                return Ok(MapEstimate { mean: Grid::from_array(mean)?, variance: Grid::from_array(variance)? });
            }
        };
        let points: Vec<Point> =
            (0..self.spans.labels().len()).map(|i| self.centre(Cell::new(i % self.width, i / self.width))).collect();
        let p = model.predict(&points, self.spans.labels())?;
        Ok(MapEstimate {
            mean: Grid::from_vec(self.width, self.height, p.mean)?,
            variance: Grid::from_vec(self.width, self.height, p.variance)?,
        })
    }

    /// The posterior mean at every cell by the lattice fast path (one matrix product per class).
    pub fn mean(&self) -> Result<Grid<f64>, NavError> {
        let values = self.with_mean(<[f64]>::to_vec)?;
        Ok(Grid::from_vec(self.width, self.height, values)?)
    }

    /// The posterior mean of every cell, row-major (what [`Self::mean`] returns), lent to `f`
    /// without a copy of the map.
    pub fn with_mean<T>(&self, f: impl FnOnce(&[f64]) -> T) -> Result<T, NavError> {
        let (xs, ys) = self.centres();
        let compute = |which: &(dyn Fn(u32) -> bool + Sync), out: &mut [f64]| -> Result<(), NavError> {
            match &self.model {
                Model::Exact(m) => m.predict_mean_lattice_spans_into(&xs, &ys, &self.spans, which, out)?,
                Model::ReducedRank(m) => m.predict_mean_lattice_into(&xs, &ys, self.spans.labels(), which, out)?,
            }
            Ok(())
        };
        let mut cache = self.mean_cache.lock();
        let generation = self.changes.generation;
        let cached = match cache.take() {
            Some(mut c) => {
                let stale = self.labels_changed_since(c.generation);
                compute(&|l| stale.binary_search(&l).is_ok(), &mut c.values)?;
                c.generation = generation;
                c
            }
            None => {
                let mut values = vec![0.0; self.spans.labels().len()];
                compute(&|_| true, &mut values)?;
                CachedMean { values, generation }
            }
        };
        let out = f(&cached.values);
        *cache = Some(cached);
        Ok(out)
    }

    /// The cell centres along x and along y, metres.
    fn centres(&self) -> (Vec<f64>, Vec<f64>) {
        let xs: Vec<f64> = (0..self.width).map(|x| self.centre(Cell::new(x, 0)).x).collect();
        let ys: Vec<f64> = (0..self.height).map(|y| self.centre(Cell::new(0, y)).y).collect();
        (xs, ys)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use terrawatt_terrain::ClassId;

    fn map() -> TerrainMap {
        let classes: Vec<ClassId> = (0..30).map(|i| ClassId(if i % 6 < 3 { 0 } else { 1 })).collect();
        TerrainMap::new(Grid::from_vec(6, 5, classes).unwrap(), 2.0).unwrap()
    }

    fn config(kernel: KernelKind) -> GpConfig {
        GpConfig::from_ron_str(&format!(
            "(kernel: {kernel:?}, noise_std: 0.5, default: (mean: 40.0, signal_std: 5.0, length_scale_m: 4.0, offset_std: 3.0))"
        ))
        .unwrap()
    }

    /// Which labels changed since a generation: those of the batches taken in and of the
    /// classes refitted since, and no other; and each label's cells as runs.
    #[test]
    fn the_labels_changed_since_are_the_measured_and_refitted_ones() {
        let mut e = MapEstimator::new(&map(), &config(KernelKind::PerClass)).unwrap();
        assert_eq!((e.generation(), e.labels_changed_since(0)), (0, vec![]));
        let at = |x, y, v| Measurement { cell: Cell::new(x, y), energy_j_per_m: v };
        e.add(&(0..5u32).map(|y| at(1, y as usize, 30.0 + f64::from(y))).collect::<Vec<_>>()).unwrap();
        let g1 = e.generation();
        assert_eq!(e.labels_changed_since(0), vec![0]);
        assert_eq!(e.labels_changed_since(g1), Vec::<u32>::new());
        e.add(&[at(4, 2, 50.0)]).unwrap();
        assert_eq!(e.labels_changed_since(g1), vec![1]);
        assert_eq!(e.labels_changed_since(0), vec![0, 1]);
        let g2 = e.generation();
        // A refit without new measurements (class 0 has 5, class 1 one: only 0 refits).
        e.refit(&terrawatt_gp::FitGrid::default_for(8.0), 2, &mut Default::default()).unwrap();
        assert_eq!(e.labels_changed_since(g2), vec![0]);
        assert_eq!(e.runs_of(&[1]), (0..5).map(|y| (y, 3, 6)).collect::<Vec<_>>());
        assert_eq!(e.runs_of(&[1, 0]).len(), 10);
        assert_eq!(e.runs_of(&[7]), vec![]);
    }

    #[test]
    fn a_path_energy_is_the_sum_of_its_moves_with_the_covariance_of_its_cells() {
        let mut e = MapEstimator::new(&map(), &config(KernelKind::PerClass)).unwrap();
        e.add(&[Measurement { cell: Cell::new(1, 1), energy_j_per_m: 52.0 }]).unwrap();
        let path = [Cell::new(0, 0), Cell::new(1, 1), Cell::new(2, 1), Cell::new(3, 1), Cell::new(3, 2)];
        let pe = e.path_energy(&path).unwrap();
        // The mean: the moves' energies on the posterior mean, d·(c_a + c_b)/2.
        let post = e.posterior().unwrap();
        let mean: f64 = path
            .windows(2)
            .map(|w| {
                let (a, b) = (e.centre(w[0]), e.centre(w[1]));
                terrawatt_energy::flat_move_energy_j(post.mean[w[0]], post.mean[w[1]], (a[0] - b[0]).hypot(a[1] - b[1]))
            })
            .sum();
        assert!((pe.mean_j - mean).abs() < 1e-9 * mean, "{} vs {mean}", pe.mean_j);
        // The std lies between the fully correlated bound (Σ wσ) and the independent one.
        let w = [2f64.sqrt(), 2f64.sqrt() + 1.0, 2.0, 1.0 + 1.0, 1.0];
        let sd: Vec<f64> = path.iter().map(|c| post.variance[*c].sqrt()).collect();
        let correlated: f64 = w.iter().zip(&sd).map(|(a, b)| a * b).sum();
        let independent = w.iter().zip(&sd).map(|(a, b)| (a * b).powi(2)).sum::<f64>().sqrt();
        assert!(pe.std_j < correlated && pe.std_j > independent, "{} not in ({independent}, {correlated})", pe.std_j);
        // Probabilities and intervals of the Gaussian.
        let g = PathEnergy { mean_j: 100.0, std_j: 10.0 };
        assert!((g.probability_within(110.0) - 0.841_344_746_068_542_9).abs() < 1e-12);
        let (lo, hi) = g.interval(0.9);
        assert!((hi - 116.448_536_269_514_7).abs() < 1e-7 && (lo - 83.551_463_730_485_3).abs() < 1e-7, "{lo} {hi}");
        assert!(e.path_energy(&[Cell::new(9, 9)]).is_err());
    }

    #[test]
    fn per_class_keeps_classes_apart_and_distance_only_does_not() {
        let m = [Measurement { cell: Cell::new(2, 2), energy_j_per_m: 70.0 }];
        let mut ours = MapEstimator::new(&map(), &config(KernelKind::PerClass)).unwrap();
        ours.add(&m).unwrap();
        let mut local = MapEstimator::new(&map(), &config(KernelKind::DistanceOnly)).unwrap();
        local.add(&m).unwrap();
        let (po, pl) = (ours.posterior().unwrap(), local.posterior().unwrap());
        // (3, 2) is class 1, next to the measured class-0 cell.
        assert!((po.mean[Cell::new(3, 2)] - 40.0).abs() < 1e-12, "other class unchanged");
        assert!(pl.mean[Cell::new(3, 2)] > 50.0, "distance-only spreads across classes");
        assert!(po.mean[Cell::new(0, 0)] > 45.0, "same class moved, offset term reaches far");
        // The lattice fast path is the same mean.
        for (a, b) in ours.mean().unwrap().as_slice().iter().zip(po.mean.as_slice()) {
            assert!((a - b).abs() < 1e-9 * (1.0 + b.abs()));
        }
    }

    #[test]
    fn the_reduced_rank_estimator_agrees_with_the_exact_one() {
        // 40 × 30 cells of 1 m, three classes in bands, length scale 6 m, an offset std.
        let classes: Vec<ClassId> = (0..1200).map(|i| ClassId(u16::try_from((i % 40) / 14).unwrap())).collect();
        let map = TerrainMap::new(Grid::from_vec(40, 30, classes).unwrap(), 1.0).unwrap();
        let text = |approx: &str| {
            format!(
                "(kernel: PerClass, noise_std: 1.0, default: (mean: 40.0, signal_std: 6.0, length_scale_m: 6.0, offset_std: 2.0), \
                 classes: {{ 1: (mean: 60.0, signal_std: 9.0, length_scale_m: 9.0, offset_std: 0.0) }}, approximation: {approx})"
            )
        };
        let mut exact = MapEstimator::new(&map, &GpConfig::from_ron_str(&text("Exact")).unwrap()).unwrap();
        let mut rr = MapEstimator::new(&map, &GpConfig::from_ron_str(&text("ReducedRank()")).unwrap()).unwrap();
        // Class 2 gets no measurement: both give its prior.
        let ms: Vec<Measurement> = (0..120u32)
            .map(|i| Measurement {
                cell: Cell::new((i as usize * 7) % 28, (i as usize * 11) % 30),
                energy_j_per_m: 45.0 + f64::from(i % 9),
            })
            .collect();
        for batch in ms.chunks(10) {
            exact.add(batch).unwrap();
            rr.add(batch).unwrap();
        }
        assert_eq!((exact.len(), rr.len()), (120, 120));
        let (a, b) = (exact.posterior().unwrap(), rr.posterior().unwrap());
        let tol = 1e-4 * 9.0;
        for ((ma, va), (mb, vb)) in
            a.mean.as_slice().iter().zip(a.variance.as_slice()).zip(b.mean.as_slice().iter().zip(b.variance.as_slice()))
        {
            assert!((ma - mb).abs() < tol && (va.sqrt() - vb.sqrt()).abs() < tol, "{ma} {mb} / {va} {vb}");
        }
        for (x, y) in rr.mean().unwrap().as_slice().iter().zip(b.mean.as_slice()) {
            assert!((x - y).abs() < 1e-9 * y.abs());
        }
        let path: Vec<Cell> = (0..35).map(|x| Cell::new(x, 10 + x / 5)).collect();
        let (pa, pb) = (exact.path_energy(&path).unwrap(), rr.path_energy(&path).unwrap());
        assert!(
            (pa.mean_j - pb.mean_j).abs() < 1e-4 * pa.mean_j && (pa.std_j - pb.std_j).abs() < 1e-3 * pa.std_j,
            "{pa:?} {pb:?}"
        );
        assert!(
            (exact.log_marginal_likelihood() - rr.log_marginal_likelihood()).abs()
                < 1e-3 * exact.log_marginal_likelihood().abs()
        );
        assert!(rr.model().is_none() && exact.model().is_some());
        let err = rr.refit(&terrawatt_gp::FitGrid::default_for(10.0), 1, &mut Default::default()).unwrap_err();
        assert!(err.to_string().contains("exact GP"), "{err}");
    }

    #[test]
    fn outside_measurements_are_rejected() {
        let mut e = MapEstimator::new(&map(), &config(KernelKind::PerClass)).unwrap();
        let err = e.add(&[Measurement { cell: Cell::new(6, 0), energy_j_per_m: 1.0 }]).unwrap_err();
        assert!(err.to_string().contains("outside the 6×5 map"), "{err}");
    }

    /// The cached mean (only the classes measured since are recomputed) equals the full
    /// lattice mean bit for bit after every batch, for batches in one class, several classes,
    /// none, a failed batch, a refit, and on a clone.
    #[test]
    fn the_cached_mean_is_the_full_mean_after_every_batch() {
        let classes: Vec<ClassId> = (0..20u16 * 14).map(|i| ClassId((i % 20) / 7 + 3 * ((i / 20) / 7))).collect();
        let map = TerrainMap::new(Grid::from_vec(20, 14, classes).unwrap(), 1.5).unwrap();
        for approximation in [Approximation::Exact, Approximation::ReducedRank { basis_per_axis: None }] {
            let mut config = config(KernelKind::PerClass);
            config.approximation = approximation;
            let mut e = MapEstimator::new(&map, &config).unwrap();
            let full = |e: &MapEstimator| {
                let (xs, ys) = e.centres();
                let m = match &e.model {
                    Model::Exact(m) => m.predict_mean_lattice(&xs, &ys, e.spans.labels()).unwrap(),
                    Model::ReducedRank(m) => m.predict_lattice(&xs, &ys, e.spans.labels(), false).unwrap().0,
                };
                m.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
            };
            let bits = |g: Grid<f64>| g.as_slice().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(e.mean().unwrap()), full(&e));
            let batches: [&[(usize, usize)]; 5] =
                [&[(1, 1), (2, 1)], &[(10, 2)], &[(1, 9), (15, 12), (3, 3)], &[], &[(19, 13), (0, 0)]];
            for (k, batch) in batches.iter().enumerate() {
                let batch: Vec<Measurement> = batch
                    .iter()
                    .map(|&(x, y)| Measurement {
                        cell: Cell::new(x, y),
                        energy_j_per_m: 30.0 + f64::from(u32::try_from(x * 3 + y + k).unwrap()),
                    })
                    .collect();
                e.add(&batch).unwrap();
                assert_eq!(bits(e.mean().unwrap()), full(&e), "{approximation:?}: after batch {k}");
                let _ = e.add(&[Measurement { cell: Cell::new(2, 2), energy_j_per_m: f64::NAN }]);
                assert_eq!(bits(e.mean().unwrap()), full(&e), "{approximation:?}: after a refused batch {k}");
                assert_eq!(bits(e.clone().mean().unwrap()), full(&e), "{approximation:?}: a clone, batch {k}");
            }
            if approximation == Approximation::Exact {
                let grid = terrawatt_gp::FitGrid::default_for(20.0);
                e.refit(&grid, 2, &mut std::collections::BTreeMap::new()).unwrap();
                assert_eq!(bits(e.mean().unwrap()), full(&e), "after a refit");
            }
        }
    }
}
