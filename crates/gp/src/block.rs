//! The per-class block-diagonal GP: one independent [`Gp`] per class label.

use ndarray::Array2;
use std::collections::BTreeMap;

use rayon::prelude::*;

use crate::{Gp, GpError, Hyperparameters, LatticeForm, Point, Posterior};

/// Each label's runs `(y, x_start, x_end)` along the rows, and per block of rows its merged
/// column ranges.
type SpansByLabel = BTreeMap<u32, (Vec<(usize, usize, usize)>, PerBlock)>;

/// Column ranges `(x_start, x_end)` per block of rows.
type PerBlock = Vec<Vec<(usize, usize)>>;

/// A lattice's labels (row-major, rows of a given width) with where each label's cells lie:
/// its runs along the rows, and, per block of rows of the lattice fast path, the column ranges
/// its cells cover there (the runs merged where they overlap or lie less than 32 columns apart,
/// so that no product is tiny). Made once for a map whose labels do not change
/// ([`ClassBlockGp::predict_mean_lattice_spans_into`]).
#[derive(Debug, Clone)]
pub struct LatticeSpans {
    width: usize,
    labels: Vec<u32>,
    spans: SpansByLabel,
}

impl LatticeSpans {
    /// The spans of `labels`, row-major in rows of `width` cells (a last partial row counts as a
    /// row).
    pub fn new(width: usize, labels: Vec<u32>) -> Self {
        let spans = spans_by_label(width, &labels);
        Self { width, labels, spans }
    }

    /// The labels, row-major.
    pub fn labels(&self) -> &[u32] {
        &self.labels
    }

    /// The cells of `label` as runs `(y, x_start, x_end)` along the rows (`x_end` one past the
    /// last), by row and column; none for a label no cell has.
    pub fn runs(&self, label: u32) -> &[(usize, usize, usize)] {
        self.spans.get(&label).map_or(&[], |(runs, _)| runs)
    }
}

/// [`LatticeSpans`]' spans of `labels` in rows of `width`.
fn spans_by_label(width: usize, labels: &[u32]) -> SpansByLabel {
    const GAP: usize = 32;
    let block_rows = crate::single::LATTICE_BLOCK;
    let blocks = if width == 0 { 0 } else { labels.len().div_ceil(width).div_ceil(block_rows) };
    let mut by_label = SpansByLabel::new();
    for (y, row) in labels.chunks(width.max(1)).enumerate() {
        let mut x = 0;
        while x < row.len() {
            let l = row[x];
            let end = x + row[x..].iter().take_while(|&&v| v == l).count();
            let (runs, per_block) = by_label.entry(l).or_insert_with(|| (Vec::new(), vec![Vec::new(); blocks]));
            runs.push((y, x, end));
            per_block[y / block_rows].push((x, end));
            x = end;
        }
    }
    for (_, per_block) in by_label.values_mut() {
        for runs in per_block.iter_mut() {
            runs.sort_unstable();
            let mut merged: Vec<(usize, usize)> = Vec::with_capacity(runs.len());
            for &(lo, hi) in runs.iter() {
                match merged.last_mut() {
                    Some(last) if lo <= last.1 + GAP => last.1 = last.1.max(hi),
                    _ => merged.push((lo, hi)),
                }
            }
            *runs = merged;
        }
    }
    by_label
}

/// Points with their values (or weights), per class label.
pub(crate) type ByLabel = BTreeMap<u32, (Vec<Point>, Vec<f64>)>;

/// `(points, values)` grouped by their labels (in label order, each group in input order), or a
/// length mismatch named `what`.
pub(crate) fn by_label(
    points: &[Point],
    labels: &[u32],
    values: &[f64],
    what: &'static str,
) -> Result<ByLabel, GpError> {
    if points.len() != labels.len() || points.len() != values.len() {
        return Err(GpError::LengthMismatch { what, left: points.len(), right: labels.len().min(values.len()) });
    }
    let mut groups = ByLabel::new();
    for ((p, &l), &v) in points.iter().zip(labels).zip(values) {
        let e = groups.entry(l).or_default();
        e.0.push(*p);
        e.1.push(v);
    }
    Ok(groups)
}

/// One independent GP per class label (the kernel is zero across classes), each with its own
/// hyperparameters (a default, overridden per class) and one shared noise std.
#[derive(Debug, Clone)]
pub struct ClassBlockGp {
    noise_std: f64,
    default: Hyperparameters,
    overrides: BTreeMap<u32, Hyperparameters>,
    classes: BTreeMap<u32, Gp>,
    form: LatticeForm,
}

impl ClassBlockGp {
    /// A model with no measurements.
    pub fn new(
        default: Hyperparameters,
        overrides: BTreeMap<u32, Hyperparameters>,
        noise_std: f64,
    ) -> Result<Self, GpError> {
        // Validate everything once, through the same constructor the classes will use.
        Gp::new(default, noise_std)?;
        for h in overrides.values() {
            Gp::new(*h, noise_std)?;
        }
        Ok(Self { noise_std, default, overrides, classes: BTreeMap::new(), form: LatticeForm::Auto })
    }

    /// Chooses how every class's lattice mean is computed ([`LatticeForm`]; [`LatticeForm::Auto`]
    /// unless set).
    pub fn set_lattice_form(&mut self, form: LatticeForm) {
        self.form = form;
        for gp in self.classes.values_mut() {
            gp.set_lattice_form(form);
        }
    }

    /// A class's GP as this model makes it: no measurements, its hyperparameters, the lattice
    /// form.
    fn empty_class(&self, hyper: Hyperparameters) -> Result<Gp, GpError> {
        let mut gp = Gp::new(hyper, self.noise_std)?;
        gp.set_lattice_form(self.form);
        Ok(gp)
    }

    /// The hyperparameters of a class.
    pub fn hyperparameters(&self, label: u32) -> Hyperparameters {
        self.overrides.get(&label).copied().unwrap_or(self.default)
    }

    /// The GP of a class, if it has measurements.
    pub fn class(&self, label: u32) -> Option<&Gp> {
        self.classes.get(&label)
    }

    /// Total number of measurements.
    pub fn len(&self) -> usize {
        self.classes.values().map(Gp::len).sum()
    }

    /// Whether no class has measurements.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Adds a batch of measurements with their class labels; each class's factor is extended
    /// (classes in parallel).
    pub fn add(&mut self, points: &[Point], labels: &[u32], values: &[f64]) -> Result<(), GpError> {
        let batches = by_label(points, labels, values, "points, labels and values")?;
        // Every class's update is prepared first (in parallel; a class new to the model on an
        // empty GP of its own), and only if all succeed are they written, in place: a failure
        // leaves the model as it was, and no factor is copied (a copy per batch cost as much as
        // the append itself).
        let mut empty = BTreeMap::new();
        for &label in batches.keys() {
            if !self.classes.contains_key(&label) {
                empty.insert(label, self.empty_class(self.hyperparameters(label))?);
            }
        }
        let prepared: Vec<(u32, Result<Option<crate::single::Update>, GpError>)> = batches
            .par_iter()
            .map(|(label, (pts, vals))| {
                let gp = self.classes.get(label).or_else(|| empty.get(label));
                let gp = gp.unwrap_or_else(|| unreachable!("every label of the batch has a GP"));
                (*label, gp.prepare(pts, vals))
            })
            .collect();
        let mut updates = BTreeMap::new();
        for (label, r) in prepared {
            if let Some(u) = r? {
                updates.insert(label, u);
            }
        }
        self.classes.extend(empty);
        let mut work: Vec<(&mut Gp, crate::single::Update)> = Vec::with_capacity(updates.len());
        for (label, gp) in &mut self.classes {
            if let Some(u) = updates.remove(label) {
                work.push((gp, u));
            }
        }
        work.into_par_iter().for_each(|(gp, u)| gp.commit(u));
        Ok(())
    }

    /// Posterior mean and latent variance at `queries`, each of class `labels[i]` (classes in
    /// parallel; a class without measurements gives its prior).
    pub fn predict(&self, queries: &[Point], labels: &[u32]) -> Result<Posterior, GpError> {
        if queries.len() != labels.len() {
            return Err(GpError::LengthMismatch {
                what: "queries and labels",
                left: queries.len(),
                right: labels.len(),
            });
        }
        let mut groups: BTreeMap<u32, Vec<usize>> = BTreeMap::new();
        for (i, &l) in labels.iter().enumerate() {
            groups.entry(l).or_default().push(i);
        }
        let parts: Vec<(&Vec<usize>, Posterior)> = groups
            .par_iter()
            .map(|(label, idx)| {
                let pts: Vec<Point> = idx.iter().map(|&i| queries[i]).collect();
                (idx, self.predict_class(*label, &pts))
            })
            .collect();
        let mut out = Posterior { mean: vec![0.0; queries.len()], variance: vec![0.0; queries.len()] };
        for (idx, post) in parts {
            for (k, &i) in idx.iter().enumerate() {
                out.mean[i] = post.mean[k];
                out.variance[i] = post.variance[k];
            }
        }
        Ok(out)
    }

    /// The posterior `(mean, variance)` of `Σⱼ wⱼ f(qⱼ)` with `qⱼ` of class `labels[j]`
    /// ([`Gp::linear_functional`] per class; the classes are independent, so means and
    /// variances add). A class without measurements contributes its prior.
    pub fn linear_functional(
        &self,
        queries: &[Point],
        labels: &[u32],
        weights: &[f64],
        lattice: Option<f64>,
    ) -> Result<(f64, f64), GpError> {
        let groups = by_label(queries, labels, weights, "queries, labels and weights")?;
        let parts: Vec<Result<(f64, f64), GpError>> = groups
            .par_iter()
            .map(|(label, (q, w))| match self.classes.get(label) {
                Some(gp) => gp.linear_functional(q, w, lattice),
                None => Gp::new(self.hyperparameters(*label), self.noise_std)?.linear_functional(q, w, lattice),
            })
            .collect();
        let (mut mean, mut var) = (0.0, 0.0);
        for p in parts {
            let (m, v) = p?;
            mean += m;
            var += v;
        }
        Ok((mean, var))
    }

    fn predict_class(&self, label: u32, points: &[Point]) -> Posterior {
        match self.classes.get(&label) {
            Some(gp) => gp.predict(points),
            None => {
                let h = self.hyperparameters(label);
                Posterior { mean: vec![h.mean; points.len()], variance: vec![h.prior_variance(); points.len()] }
            }
        }
    }

    /// Posterior mean at every point `(xs[j], ys[i])` of a lattice, each of class
    /// `labels[i·xs.len() + j]` (row-major), as an array of shape `(ys.len(), xs.len())`:
    /// [`Gp::predict_mean_lattice`] per class with data (classes in parallel), the prior mean
    /// elsewhere.
    pub fn predict_mean_lattice(&self, xs: &[f64], ys: &[f64], labels: &[u32]) -> Result<Array2<f64>, GpError> {
        let mut out = vec![0.0; labels.len()];
        self.predict_mean_lattice_into(xs, ys, labels, |_| true, &mut out)?;
        Ok(crate::single::lattice_array(ys.len(), xs.len(), out))
    }

    /// [`Self::predict_mean_lattice`] for the cells whose label satisfies `which` only, written
    /// into `out` (row-major, one value per cell; the other cells are left as they are). Each
    /// class's values are exactly those [`Self::predict_mean_lattice`] gives: they depend on
    /// that class's cells and measurements alone, so a caller can keep the mean of the classes
    /// that did not change and recompute the others.
    pub fn predict_mean_lattice_into(
        &self,
        xs: &[f64],
        ys: &[f64],
        labels: &[u32],
        which: impl Fn(u32) -> bool + Sync,
        out: &mut [f64],
    ) -> Result<(), GpError> {
        // The lengths are checked there (spans of labels of any length are only runs).
        self.mean_lattice_into(xs, ys, labels, &spans_by_label(xs.len(), labels), which, out)
    }

    /// [`Self::predict_mean_lattice_into`] on the labels of `spans`, whose cells were located
    /// once ([`LatticeSpans::new`]) rather than at every call: the same values, without a pass
    /// over the labels (a replan of a million-cell map makes one such call). `spans` must have
    /// rows of `xs.len()` cells.
    pub fn predict_mean_lattice_spans_into(
        &self,
        xs: &[f64],
        ys: &[f64],
        spans: &LatticeSpans,
        which: impl Fn(u32) -> bool + Sync,
        out: &mut [f64],
    ) -> Result<(), GpError> {
        if spans.width != xs.len() {
            return Err(GpError::LengthMismatch {
                what: "lattice row and spans row",
                left: xs.len(),
                right: spans.width,
            });
        }
        self.mean_lattice_into(xs, ys, &spans.labels, &spans.spans, which, out)
    }

    fn mean_lattice_into(
        &self,
        xs: &[f64],
        ys: &[f64],
        labels: &[u32],
        spans: &SpansByLabel,
        which: impl Fn(u32) -> bool + Sync,
        out: &mut [f64],
    ) -> Result<(), GpError> {
        if labels.len() != xs.len() * ys.len() {
            return Err(GpError::LengthMismatch {
                what: "lattice and labels",
                left: xs.len() * ys.len(),
                right: labels.len(),
            });
        }
        if out.len() != labels.len() {
            return Err(GpError::LengthMismatch { what: "labels and output", left: labels.len(), right: out.len() });
        }
        let w = xs.len();
        let block_rows = crate::single::LATTICE_BLOCK;
        if w == 0 || ys.is_empty() {
            return Ok(());
        }
        let mut with_data: Vec<(u32, &PerBlock)> = Vec::new();
        for (&l, (runs, merged)) in spans {
            if !which(l) {
                // Not asked for: left as it is.
            } else if self.classes.contains_key(&l) {
                with_data.push((l, merged));
            } else {
                // Cells of a class without data take its prior mean.
                let mean = self.hyperparameters(l).mean;
                for &(y, lo, hi) in runs {
                    out[y * w + lo..y * w + hi].fill(mean);
                }
            }
        }
        /// A class with data: its label, GP, row-independent part and column ranges per block.
        type ClassParts<'a> = (u32, &'a Gp, crate::single::LatticeColumns, &'a Vec<Vec<(usize, usize)>>);
        let columns: Vec<ClassParts<'_>> = with_data
            .par_iter()
            .filter_map(|&(l, s)| self.classes.get(&l).map(|gp| (l, gp, gp.lattice_columns(xs, ys), s)))
            .collect();
        // Blocks of rows in parallel, each class's products within a block one after another:
        // every cell is written once, by its class, so the result does not depend on threads.
        out.par_chunks_mut(block_rows * w).zip(ys.par_chunks(block_rows)).enumerate().for_each(|(b, (rows, block))| {
            for (l, gp, cols, spans) in &columns {
                let first = b * block_rows * w;
                gp.lattice_rows(cols, b * block_rows, block, &spans[b], rows, |i, j| labels[first + i * w + j] == *l);
            }
        });
        Ok(())
    }

    /// Replaces a class's hyperparameters and refactorises its measurements with them (the
    /// one place a factor is recomputed from scratch: the kernel itself changed).
    pub fn set_hyperparameters(&mut self, label: u32, hyper: Hyperparameters) -> Result<(), GpError> {
        let mut gp = self.empty_class(hyper)?;
        if let Some(old) = self.classes.get(&label) {
            gp.add(old.points(), old.values())?;
        }
        self.overrides.insert(label, hyper);
        if !gp.is_empty() {
            self.classes.insert(label, gp);
        }
        Ok(())
    }

    /// The labels that have measurements.
    pub fn labels(&self) -> impl Iterator<Item = u32> + '_ {
        self.classes.keys().copied()
    }

    /// The shared noise std.
    pub fn noise_std(&self) -> f64 {
        self.noise_std
    }

    /// Sum of the classes' log marginal likelihoods (the block-diagonal model's).
    pub fn log_marginal_likelihood(&self) -> f64 {
        self.classes.values().map(Gp::log_marginal_likelihood).sum()
    }
}
