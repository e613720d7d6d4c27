//! `terrawatt estimate`.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use serde::Serialize;
use terrawatt_nav::{GpConfig, MapEstimator};
use terrawatt_terrain::TerrainMap;

use crate::output::{self, Outputs};

/// Arguments of `terrawatt estimate`.
/// The inputs of a fitted GP over a class map, shared by `estimate` and `budget`.
#[derive(Debug, Args)]
pub struct GpInputs {
    /// Class map: headerless CSV grid of class ids, a PNG mask, a ROS map_server YAML, or a
    /// numpy `.npy` array of any integer dtype (rows × columns; `.npz`: member `classes`).
    #[arg(long, value_name = "C.(csv|png|yaml|npy|npz)")]
    pub classes: PathBuf,
    /// Palette for an RGB class PNG (CSV with header class,r,g,b).
    #[arg(long, value_name = "P.csv")]
    pub palette: Option<PathBuf>,
    /// Measurements: CSV with header x,y,energy (cell column, cell row, J/m).
    #[arg(long, value_name = "M.csv")]
    pub measurements: PathBuf,
    /// GP configuration (RON).
    #[arg(long, value_name = "GP.ron")]
    pub gp: PathBuf,
    /// Side of a cell in metres (positions are cell centres).
    #[arg(long, value_name = "M", default_value_t = 1.0, allow_negative_numbers = true)]
    pub cell_size: f64,
    #[command(flatten)]
    pub limits: crate::limits::CellLimit,
    #[command(flatten)]
    pub gp_limit: crate::limits::GpLimit,
}

impl GpInputs {
    /// The input files (for the output set's protection).
    pub fn files(&self) -> Vec<&std::path::Path> {
        [Some(&self.classes), self.palette.as_ref(), Some(&self.measurements), Some(&self.gp)]
            .into_iter()
            .flatten()
            .map(PathBuf::as_path)
            .collect()
    }

    /// Reads everything, checks the limits, and fits the GP.
    pub fn fit(&self) -> Result<(TerrainMap, MapEstimator)> {
        crate::inputs::check_cell_size(self.cell_size)?;
        self.limits.apply();
        let text =
            std::fs::read_to_string(&self.gp).with_context(|| format!("cannot read --gp {}", self.gp.display()))?;
        let config = GpConfig::from_ron_str(&text).with_context(|| format!("in --gp {}", self.gp.display()))?;
        let classes = crate::inputs::read_classes(&self.classes, self.palette.as_deref(), self.cell_size)?;
        let map = TerrainMap::new(classes, self.cell_size)?;
        let measurements = terrawatt_energy::read_measurements_csv(&self.measurements, map.width(), map.height())
            .context("reading the measurements (--measurements)")?;
        let per_class = config.kernel == terrawatt_nav::KernelKind::PerClass;
        let mut counts = std::collections::BTreeMap::new();
        for m in &measurements {
            let key = if per_class { map.classes()[m.cell].0 } else { 0 };
            *counts.entry(key).or_insert(0usize) += 1;
        }
        // The limit is the exact GP's (O(n²) memory); the reduced-rank GP's memory does not grow
        // with n.
        if config.approximation == terrawatt_nav::Approximation::Exact {
            self.gp_limit.check(&counts, per_class).context("--measurements")?;
        }
        let mut estimator =
            MapEstimator::new(&map, &config).with_context(|| format!("in --gp {}", self.gp.display()))?;
        estimator.add(&measurements).context("fitting the GP to the measurements")?;
        Ok((map, estimator))
    }
}

#[derive(Debug, Args)]
pub struct EstimateArgs {
    #[command(flatten)]
    inputs: GpInputs,
    /// Output CSV: x,y,class,mean,variance, one row per cell, row-major.
    #[arg(long, value_name = "OUT.csv")]
    out: PathBuf,
    /// Also render the mean map (viridis, colour bar in J/m) as PNG.
    #[arg(long, value_name = "MEAN.png")]
    png: Option<PathBuf>,
    /// Also render the posterior standard deviation map as PNG.
    #[arg(long, value_name = "STD.png")]
    std_png: Option<PathBuf>,
    /// Also write the posterior mean as a grid (J/m, `inf` on `--impassable` classes): the
    /// energy grid `terrawatt plan --energy` reads; a CSV grid, or `.npy` / `.npz` (member
    /// `energy_j_per_m`) by extension.
    #[arg(long, value_name = "MEAN.(csv|npy|npz)")]
    mean_grid: Option<PathBuf>,
    /// Also write the estimate as one numpy `.npz`: `classes` (uint16), `energy_j_per_m` (the
    /// --mean-grid values) and `std_j_per_m` (the posterior standard deviation, every cell),
    /// each of shape (height, width). `numpy.load` reads it; `terrawatt plan --energy` too.
    #[arg(long, value_name = "EST.npz")]
    npz: Option<PathBuf>,
    /// Classes that cannot be driven on, comma-separated (e.g. `2` for corn; with a ROS map,
    /// `1` occupied and `2` unknown): `inf` in `--mean-grid`, masked in the PNGs.
    #[arg(long, value_name = "C,C,...", value_delimiter = ',')]
    impassable: Vec<u16>,
    /// Also report a path's energy under the estimate (a path CSV with header `x,y`, as
    /// `terrawatt plan --out` writes): mean and standard deviation through the posterior
    /// covariance of its cells, and the 50% and 90% intervals, as JSON on stdout.
    #[arg(long, value_name = "PATH.csv")]
    path_energy: Option<PathBuf>,
    /// With --path-energy: also report P(energy ≤ B) for this budget, J.
    #[arg(long, value_name = "B", requires = "path_energy", allow_negative_numbers = true)]
    budget_j: Option<f64>,
    /// Also write the posterior mean as a Nav2 map_server map: DIR/energy.yaml and
    /// DIR/energy.pgm (`mode: raw`, J/m as OccupancyGrid values 0–99, `--impassable` classes
    /// 100 = lethal) and DIR/energy_scale.yaml (the bounds that invert the values); docs/ros2.md.
    #[arg(long, value_name = "DIR")]
    nav2: Option<PathBuf>,
    /// Also write the estimate as ROS 2 messages in an MCAP file (for Foxglove, rerun, ROS
    /// tools): `nav_msgs/msg/OccupancyGrid` on `/terrawatt/energy_mean` (the --nav2 values) and
    /// `/terrawatt/energy_std` (the posterior std, 0–99 over its own range), and
    /// `grid_map_msgs/msg/GridMap` on `/terrawatt/grid_map` (layers `energy_mean_j_per_m`,
    /// `energy_std_j_per_m`, `class`), frame `map`.
    #[arg(long, value_name = "OUT.mcap")]
    mcap: Option<PathBuf>,
    /// The J/m of values 0 and 99 in --nav2 and in --mcap's mean grid (default: the least and
    /// largest mean on the map).
    #[arg(long, value_name = "LO,HI", allow_hyphen_values = true)]
    nav2_range: Option<String>,
}

/// `LO,HI` in J/m.
fn parse_range(text: &str) -> Result<terrawatt_energy::occupancy::OccupancyScale> {
    let (lo, hi) = text.split_once(',').with_context(|| format!("{text:?} is not LO,HI"))?;
    let num = |s: &str| s.trim().parse::<f64>().with_context(|| format!("{s:?} is not a number of J/m"));
    Ok(terrawatt_energy::occupancy::OccupancyScale::new(num(lo)?, num(hi)?)?)
}

/// Where the class map lies in the ROS world frame: a map_server class map's origin, else the
/// lower-left corner at the world origin (docs/ros2.md).
pub fn map_frame(inputs: &GpInputs, height: usize) -> Result<terrawatt_ros::GridPlacement> {
    let is_ros =
        inputs.classes.extension().is_some_and(|e| e.eq_ignore_ascii_case("yaml") || e.eq_ignore_ascii_case("yml"));
    let origin = if is_ros {
        terrawatt_terrain::read_ros_map(&inputs.classes)
            .with_context(|| format!("--classes {}", inputs.classes.display()))?
            .origin
    } else {
        (0.0, 0.0, 0.0)
    };
    Ok(terrawatt_ros::GridPlacement { resolution_m: inputs.cell_size, origin, height })
}

/// The given scale, else the one spanning `grid`'s finite values.
fn scale_or_spanning(
    scale: Option<terrawatt_energy::occupancy::OccupancyScale>,
    grid: &terrawatt_terrain::Grid<f64>,
    option: &str,
) -> Result<terrawatt_energy::occupancy::OccupancyScale> {
    match scale {
        Some(s) => Ok(s),
        None => terrawatt_energy::occupancy::OccupancyScale::spanning(grid).with_context(|| {
            format!("{option}: every cell is impassable; there is no energy to scale (give --nav2-range)")
        }),
    }
}

/// The files `--nav2 DIR` writes.
const NAV2_FILES: [&str; 3] = ["energy.yaml", "energy.pgm", "energy_scale.yaml"];

/// Writes the Nav2 map of `mean` (J/m, `inf` impassable) into `dir`: the map_server pair in raw
/// mode and the scale that inverts it. The origin is the class map's when it is a ROS map (so the
/// energy map lies where the input map did), else `[0, 0, 0]`: the lower-left corner of the map
/// at the world origin, x east along the columns, y north up the rows.
fn write_nav2(
    outputs: &mut Outputs,
    dir: &std::path::Path,
    mean: &terrawatt_terrain::Grid<f64>,
    scale: Option<terrawatt_energy::occupancy::OccupancyScale>,
    inputs: &GpInputs,
) -> Result<()> {
    let scale = scale_or_spanning(scale, mean, "--nav2")?;
    let values = scale.values(mean).context("--nav2")?;
    let origin = map_frame(inputs, mean.height())?.origin;
    let (yaml, pgm) =
        terrawatt_terrain::raw_map_files(&values, NAV2_FILES[1], inputs.cell_size, origin).context("--nav2")?;
    outputs.write_bytes(&dir.join(NAV2_FILES[0]), yaml.as_bytes())?;
    outputs.write_bytes(&dir.join(NAV2_FILES[1]), &pgm)?;
    let step = (scale.hi_j_per_m - scale.lo_j_per_m) / 99.0;
    let scale_yaml = format!(
        "# terrawatt estimate --nav2: how energy.pgm's OccupancyGrid values map to J/m (docs/ros2.md)\n\
         # v in 0..99: e = lo + v / 99 * (hi - lo), within half a step; v = 100: impassable (lethal)\n\
         # Nav2 static layer with trinary_costmap: false, lethal_cost_threshold: 100 gives cost floor(v / 100 * 254)\n\
         lo_j_per_m: {:?}\nhi_j_per_m: {:?}\nstep_j_per_m: {step:?}\nmax_free_value: 99\nlethal_value: 100\n",
        scale.lo_j_per_m, scale.hi_j_per_m
    );
    outputs.write_bytes(&dir.join(NAV2_FILES[2]), scale_yaml.as_bytes())?;
    Ok(())
}

/// Reads a path CSV (header naming `x` and `y`), checking that the cells are on the map,
/// passable and consecutive cells 8-adjacent.
pub fn read_path(path: &std::path::Path, map: &TerrainMap, impassable: &[u16]) -> Result<Vec<terrawatt_terrain::Cell>> {
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .with_context(|| format!("cannot read --path-energy {}", path.display()))?;
    let headers = rdr.headers().with_context(|| format!("--path-energy {}: no header", path.display()))?.clone();
    let col = |n: &str| {
        headers
            .iter()
            .position(|h| h == n)
            .with_context(|| format!("--path-energy {}: the header must name `x` and `y`", path.display()))
    };
    let (cx, cy) = (col("x")?, col("y")?);
    let mut cells: Vec<terrawatt_terrain::Cell> = Vec::new();
    for (i, r) in rdr.records().enumerate() {
        let line = i + 2;
        let r = r.with_context(|| format!("--path-energy {} line {line}: malformed CSV", path.display()))?;
        let num = |c: usize| -> Result<usize> {
            let t = r.get(c).unwrap_or("");
            t.parse().with_context(|| {
                format!(
                    "--path-energy {} line {line}: {:?} is not a cell index",
                    path.display(),
                    terrawatt_terrain::cut_for_message(t)
                )
            })
        };
        let cell = terrawatt_terrain::Cell::new(num(cx)?, num(cy)?);
        let Some(class) = map.class_at(cell) else {
            anyhow::bail!(
                "--path-energy {} line {line}: cell {cell} is outside the {}×{} map",
                path.display(),
                map.width(),
                map.height()
            );
        };
        if impassable.contains(&class.0) {
            anyhow::bail!("--path-energy {} line {line}: cell {cell} is of impassable class {class}", path.display());
        }
        if let Some(prev) = cells.last()
            && !prev.is_8_adjacent(cell)
        {
            anyhow::bail!(
                "--path-energy {} line {line}: cell {cell} does not neighbour the previous cell {prev}",
                path.display()
            );
        }
        cells.push(cell);
    }
    if cells.is_empty() {
        anyhow::bail!("--path-energy {}: the path has no cells", path.display());
    }
    Ok(cells)
}

#[derive(Serialize)]
struct Row {
    x: usize,
    y: usize,
    class: u16,
    mean: f64,
    variance: f64,
}

/// Runs `terrawatt estimate`.
pub fn run(args: &EstimateArgs) -> Result<()> {
    let mut files = args.inputs.files();
    files.extend(args.path_energy.as_deref());
    let mut outputs = Outputs::new(files);
    outputs.plan(&args.out, "--out")?;
    for (path, what) in
        [(&args.png, "--png"), (&args.std_png, "--std-png"), (&args.mean_grid, "--mean-grid"), (&args.npz, "--npz")]
    {
        if let Some(p) = path {
            outputs.plan(p, what)?;
        }
    }
    if let Some(p) = &args.mcap {
        outputs.plan(p, "--mcap")?;
    }
    if let Some(dir) = &args.nav2 {
        for f in NAV2_FILES {
            outputs.plan_in_dir(&dir.join(f), "--nav2")?;
        }
    }
    let nav2_scale = args.nav2_range.as_deref().map(parse_range).transpose().context("--nav2-range")?;
    if nav2_scale.is_some() && args.nav2.is_none() && args.mcap.is_none() {
        anyhow::bail!("--nav2-range needs --nav2 or --mcap");
    }
    if let Some(b) = args.budget_j
        && !b.is_finite()
    {
        anyhow::bail!("--budget-j must be a finite number of joules, got {b}");
    }
    let (map, estimator) = args.inputs.fit()?;
    let path_cells = args.path_energy.as_deref().map(|p| read_path(p, &map, &args.impassable)).transpose()?;
    let posterior = estimator.posterior()?;
    if let Some(((cell, _), _)) = posterior
        .mean
        .iter_cells()
        .zip(posterior.variance.as_slice())
        .find(|((_, m), v)| !(m.is_finite() && v.is_finite()))
    {
        anyhow::bail!(
            "the posterior at cell {cell} is not finite; the GP's values are out of range for these measurements"
        );
    }
    let rows = map.classes().iter_cells().map(|(cell, class)| Row {
        x: cell.x,
        y: cell.y,
        class: class.0,
        mean: posterior.mean[cell],
        variance: posterior.variance[cell],
    });
    output::write_csv_with_header(&mut outputs, &args.out, &["x", "y", "class", "mean", "variance"], rows)?;
    let masked = |g: &terrawatt_terrain::Grid<f64>| {
        let mut g = g.clone();
        for (class, v) in map.classes().as_slice().iter().zip(g.as_mut_slice()) {
            if args.impassable.contains(&class.0) {
                *v = f64::INFINITY;
            }
        }
        g
    };
    if let Some(path) = &args.mean_grid {
        let mean = masked(&posterior.mean);
        let layer = terrawatt_terrain::GridLayer::Number(&mean);
        output::write_grid(&mut outputs, path, layer, terrawatt_energy::ENERGY_RULE.member)?;
    }
    if let Some(path) = &args.npz {
        let mean = masked(&posterior.mean);
        let std = posterior.variance.map(|v| v.max(0.0).sqrt());
        let layers = [
            (terrawatt_terrain::CLASS_RULE.member, terrawatt_terrain::GridLayer::Class(map.classes())),
            (terrawatt_energy::ENERGY_RULE.member, terrawatt_terrain::GridLayer::Number(&mean)),
            ("std_j_per_m", terrawatt_terrain::GridLayer::Number(&std)),
        ];
        outputs.write(path, |w| Ok(terrawatt_terrain::write_npz(w, &layers)?))?;
    }
    if let Some(dir) = &args.nav2 {
        write_nav2(&mut outputs, dir, &masked(&posterior.mean), nav2_scale, &args.inputs)?;
    }
    if let Some(path) = &args.mcap {
        let mean = masked(&posterior.mean);
        let std = masked(&posterior.variance.map(|v| v.max(0.0).sqrt()));
        let mean_scale = scale_or_spanning(nav2_scale, &mean, "--mcap")?;
        let std_scale = scale_or_spanning(None, &std, "--mcap")?;
        let frame = map_frame(&args.inputs, mean.height())?;
        let mut file = terrawatt_ros::McapFile::new()?;
        for (topic, grid, scale) in
            [("/terrawatt/energy_mean", &mean, mean_scale), ("/terrawatt/energy_std", &std, std_scale)]
        {
            let values = scale.values(grid).context("--mcap")?;
            let msg = terrawatt_ros::nav_msgs::occupancy_grid(&values, &frame, "map", 0)?;
            file.write(topic, "nav_msgs/msg/OccupancyGrid", 0, &msg)?;
        }
        let nan_where_impassable =
            |g: &terrawatt_terrain::Grid<f64>| g.map(|&v| if v.is_finite() { v } else { f64::NAN });
        let class = map.classes().map(|c| f64::from(c.0));
        let layers = [
            ("energy_mean_j_per_m", &nan_where_impassable(&mean)),
            ("energy_std_j_per_m", &nan_where_impassable(&std)),
            ("class", &class),
        ];
        let msg = terrawatt_ros::grid_map_msgs::grid_map(&layers, &frame, "map", 0)?;
        file.write("/terrawatt/grid_map", "grid_map_msgs/msg/GridMap", 0, &msg)?;
        outputs.write_bytes(path, &file.finish()?)?;
    }
    if let Some(png) = &args.png {
        let bytes = terrawatt_figures::scenario_figure(
            "posterior mean energy per metre",
            &masked(&posterior.mean),
            args.inputs.cell_size,
            &[],
        )?;
        outputs.write_bytes(png, &bytes)?;
    }
    if let Some(png) = &args.std_png {
        let std = masked(&posterior.variance.map(|v| v.sqrt()));
        let bytes =
            terrawatt_figures::scenario_figure("posterior standard deviation", &std, args.inputs.cell_size, &[])?;
        outputs.write_bytes(png, &bytes)?;
    }
    let report = match &path_cells {
        Some(cells) => {
            let pe = estimator.path_energy(cells).context("the path's energy (--path-energy)")?;
            let (i50, i90) = (pe.interval(0.5), pe.interval(0.9));
            Some(serde_json::json!({
                "energy_mean_j": pe.mean_j,
                "energy_std_j": pe.std_j,
                "interval_50_j": [i50.0, i50.1],
                "interval_90_j": [i90.0, i90.1],
                "budget_j": args.budget_j,
                "p_within_budget": args.budget_j.map(|b| pe.probability_within(b)),
            }))
        }
        None => None,
    };
    outputs.commit()?;
    match report {
        Some(r) => crate::stdout::println(&r.to_string()),
        None => Ok(()),
    }
}
