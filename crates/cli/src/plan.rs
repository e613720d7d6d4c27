//! `terrawatt plan`.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use serde::Serialize;
use terrawatt_energy::EnergyGrid;
use terrawatt_planners::GridGraph;
use terrawatt_terrain::Cell;

use crate::output::{self, Outputs};

/// Arguments of `terrawatt plan`.
#[derive(Debug, Args)]
pub struct PlanArgs {
    /// Energy grid, J/m per cell, `inf` = impassable: a headerless CSV grid, a numpy `.npy`
    /// array (rows × columns, any float or integer dtype) or a `.npz` (member `energy_j_per_m`,
    /// as `estimate --npz` writes).
    #[arg(long, value_name = "E.(csv|npy|npz)")]
    energy: PathBuf,
    /// Start cell as X,Y (column, row; row 0 at the top).
    #[arg(long, value_name = "X,Y", value_parser = parse_cell)]
    from: Cell,
    /// Goal cell as X,Y.
    #[arg(long, value_name = "X,Y", value_parser = parse_cell)]
    to: Cell,
    /// Side of a cell in metres.
    #[arg(long, value_name = "M", default_value_t = 1.0, allow_negative_numbers = true)]
    cell_size: f64,
    /// Also write the path as CSV with header `x,y`.
    #[arg(long, value_name = "path.csv")]
    out: Option<PathBuf>,
    /// Also write the path as GeoJSON: a LineString of cell centres in the map frame, metres.
    #[arg(long, value_name = "path.geojson")]
    geojson: Option<PathBuf>,
    /// Write the GeoJSON in the world frame of this ROS map (its origin and yaw; the map must
    /// have the energy grid's shape and --cell-size as resolution).
    /// Also write the path and the energy grid as ROS 2 messages in an MCAP file:
    /// `nav_msgs/msg/Path` on `/terrawatt/plan` (cell centres, each pose heading to the next) and
    /// `nav_msgs/msg/OccupancyGrid` on `/terrawatt/energy` (J/m as values 0–99, impassable 100),
    /// frame `map` — in the world frame of --ros-frame if given.
    #[arg(long, value_name = "OUT.mcap")]
    mcap: Option<PathBuf>,
    /// Write the GeoJSON (and --mcap) in the world frame of this ROS map (its origin and yaw; the
    /// map must have the energy grid's shape and --cell-size as resolution).
    #[arg(long, value_name = "MAP.yaml", conflicts_with = "geo_frame")]
    ros_frame: Option<PathBuf>,
    /// Write the GeoJSON in the coordinate reference system of this georeferenced GeoTIFF
    /// (e.g. the DEM: its tiepoint and pixel scale; it must have the energy grid's shape and
    /// --cell-size as pixel size); the EPSG code, if the file has one, goes into `crs`.
    #[arg(long, value_name = "DEM.tif", requires = "geojson")]
    geo_frame: Option<PathBuf>,
    /// Elevation grid (CSV grid, GeoTIFF, or numpy `.npy`/`.npz` member `elevation_m`; metres)
    /// for the gravity term; moves become directed.
    #[arg(long, value_name = "H.csv", requires = "mass_kg")]
    elevation: Option<PathBuf>,
    /// Robot mass in kg for the gravity term (with --elevation).
    #[arg(long, value_name = "M", requires = "elevation", allow_negative_numbers = true)]
    mass_kg: Option<f64>,
    /// Exact search algorithm (both give the optimal cost).
    #[arg(long, value_enum, default_value_t = Algorithm::Dijkstra)]
    algorithm: Algorithm,
    #[command(flatten)]
    limits: crate::limits::CellLimit,
}

/// The exact search to run.
#[derive(Debug, Clone, Copy, ValueEnum)]
enum Algorithm {
    /// Dijkstra's algorithm with early exit.
    Dijkstra,
    /// A* with the floor-cost × octile-distance heuristic.
    Astar,
}

/// Parses `X,Y` into a cell.
pub fn parse_cell(text: &str) -> Result<Cell, String> {
    let bad = || format!("expected X,Y with non-negative whole numbers (column,row), got {text:?}");
    let (x, y) = text.split_once(',').ok_or_else(bad)?;
    let x = x.trim().parse::<usize>().map_err(|_| bad())?;
    let y = y.trim().parse::<usize>().map_err(|_| bad())?;
    Ok(Cell::new(x, y))
}

#[derive(Serialize)]
struct PlanJson {
    cost_j: f64,
    length_m: f64,
    cells: Vec<Cell>,
}

/// Runs `terrawatt plan`.
pub fn run(args: &PlanArgs) -> Result<()> {
    crate::inputs::check_cell_size(args.cell_size)?;
    args.limits.apply();
    let inputs = [Some(&args.energy), args.elevation.as_ref(), args.ros_frame.as_ref(), args.geo_frame.as_ref()];
    let mut outputs = Outputs::new(inputs.into_iter().flatten().map(PathBuf::as_path));
    if let Some(out) = &args.out {
        outputs.plan(out, "--out")?;
    }
    if let Some(out) = &args.mcap {
        outputs.plan(out, "--mcap")?;
    }
    if let Some(out) = &args.geojson {
        outputs.plan(out, "--geojson")?;
    }
    let mut energy = EnergyGrid::read(&args.energy).context("reading the energy grid (--energy)")?;
    let mut graph = GridGraph::new(&energy, args.cell_size).context("building the grid graph")?;
    if let (Some(path), Some(mass_kg)) = (&args.elevation, args.mass_kg) {
        let e = crate::inputs::elevation(path, args.cell_size)?;
        let (sloped, nodata) = graph
            .with_elevation_nodata(&e.grid, mass_kg)
            .with_context(|| format!("using {} as the elevation of {}", path.display(), args.energy.display()))?;
        graph = sloped;
        if !nodata.is_empty() {
            eprintln!(
                "note: {} cells of --elevation {} are nodata (value {}); they are impassable",
                nodata.len(),
                path.display(),
                e.nodata.as_deref().unwrap_or("?")
            );
            // The written energy map shows them impassable too, as the plan saw them.
            energy = energy.with_impassable_cells(nodata);
        }
    }
    // Read before planning, so that a bad map leaves no output at all.
    let ros = args
        .ros_frame
        .as_deref()
        .map(|p| crate::inputs::ros_map(p, "--ros-frame", args.cell_size, Some(energy.grid().shape())))
        .transpose()?;
    let geo = args
        .geo_frame
        .as_deref()
        .map(|p| crate::inputs::geo_frame(p, args.cell_size, energy.grid().shape(), "the energy grid"))
        .transpose()?;
    let path = match args.algorithm {
        Algorithm::Dijkstra => terrawatt_planners::dijkstra(&graph, args.from, args.to),
        Algorithm::Astar => terrawatt_planners::astar(&graph, args.from, args.to),
    }
    .with_context(|| format!("planning on {}", args.energy.display()))?;
    if !(path.cost_j.is_finite() && path.length_m.is_finite()) {
        anyhow::bail!("the path's energy or length is not finite (costs or cell size too large)");
    }
    if let Some(out) = &args.out {
        #[derive(Serialize)]
        struct Row {
            x: usize,
            y: usize,
        }
        output::write_csv_with_header(
            &mut outputs,
            out,
            &["x", "y"],
            path.cells.iter().map(|c| Row { x: c.x, y: c.y }),
        )?;
    }
    if let Some(out) = &args.geojson {
        // One transform, world_from_map, for whichever frame was given.
        let world = match (&ros, &geo) {
            (Some(r), _) => Some(r.frame()?),
            (_, Some(g)) => Some(g.frame(args.cell_size)?),
            _ => None,
        };
        let coordinates: Vec<[f64; 2]> = path
            .cells
            .iter()
            .map(|&c| {
                let centre = terrawatt_terrain::cell_centre_m(c, args.cell_size);
                let p = world.as_ref().map_or(centre, |f| f.to_world(centre));
                [p.x, p.y]
            })
            .collect();
        let frame = if ros.is_some() {
            "ROS world frame of --ros-frame (map_server origin and yaw), metres".to_owned()
        } else if let Some(g) = &geo {
            g.epsg.map_or_else(|| "the CRS of --geo-frame".to_owned(), |c| format!("EPSG:{c} (--geo-frame)"))
        } else {
            "map: origin at the top-left corner of cell (0, 0), x along columns, y along rows, metres".to_owned()
        };
        // RFC 7946 §3.1.4: a LineString has two or more positions; a path of one cell (start =
        // goal) is a Point.
        let geometry = match coordinates.as_slice() {
            [only] => serde_json::json!({ "type": "Point", "coordinates": only }),
            _ => serde_json::json!({ "type": "LineString", "coordinates": coordinates }),
        };
        let mut feature = serde_json::json!({
            "type": "FeatureCollection",
            "features": [{
                "type": "Feature",
                "geometry": geometry,
                "properties": {
                    "cost_j": path.cost_j,
                    "length_m": path.length_m,
                    "frame": frame,
                },
            }],
        });
        if let Some(code) = geo.and_then(|g| g.epsg) {
            // The GeoJSON 2008 `crs` member (RFC 7946 dropped it, GIS tools still read it).
            feature["crs"] = serde_json::json!({ "type": "name", "properties": { "name": format!("urn:ogc:def:crs:EPSG::{code}") } });
        }
        outputs.write(out, |w| Ok(serde_json::to_writer_pretty(w, &feature)?))?;
    }
    if let Some(out) = &args.mcap {
        let frame = terrawatt_ros::GridPlacement {
            resolution_m: args.cell_size,
            origin: ros.as_ref().map_or((0.0, 0.0, 0.0), |r| r.origin),
            height: energy.grid().height(),
        };
        let scale = terrawatt_energy::occupancy::OccupancyScale::spanning(energy.grid())
            .context("--mcap: every cell is impassable")?;
        let values = scale.values(energy.grid()).context("--mcap")?;
        let mut file = terrawatt_ros::McapFile::new()?;
        file.write(
            "/terrawatt/energy",
            "nav_msgs/msg/OccupancyGrid",
            0,
            &terrawatt_ros::nav_msgs::occupancy_grid(&values, &frame, "map", 0)?,
        )?;
        file.write(
            "/terrawatt/plan",
            "nav_msgs/msg/Path",
            0,
            &terrawatt_ros::nav_msgs::path(&path.cells, &frame, "map", 0)?,
        )?;
        outputs.write_bytes(out, &file.finish()?)?;
    }
    let json = PlanJson { cost_j: path.cost_j, length_m: path.length_m, cells: path.cells };
    let text = serde_json::to_string(&json)?;
    outputs.commit()?;
    crate::stdout::println(&text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_parse() {
        assert_eq!(parse_cell("3,4"), Ok(Cell::new(3, 4)));
        assert_eq!(parse_cell(" 3 , 4 "), Ok(Cell::new(3, 4)));
        for bad in ["3", "3,", "-1,2", "1.5,2", "a,b", "1,2,3"] {
            assert!(parse_cell(bad).is_err(), "{bad:?}");
        }
    }
}
