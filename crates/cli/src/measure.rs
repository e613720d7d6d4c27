//! `terrawatt measure`.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use serde::Serialize;
use terrawatt_energy::telemetry::{Gravity, TelemetryOptions, measurements_from_telemetry, read_telemetry_csv};

use crate::output::{self, Outputs};

/// Arguments of `terrawatt measure`.
#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("log").required(true).args(["telemetry", "bag"])))]
#[command(group(clap::ArgGroup::new("frame").args(["ros_frame", "geo_frame"])))]
pub struct MeasureArgs {
    /// Robot log CSV with at least t_s,x_m,y_m,voltage_v,current_a (map frame, metres).
    #[arg(long, value_name = "LOG.csv")]
    telemetry: Option<PathBuf>,
    /// A rosbag2 recording in MCAP instead of --telemetry: power and pose topics (below), poses
    /// interpolated at the power samples, in the world frame of --ros-frame or the CRS of
    /// --geo-frame (one of them required).
    #[arg(long, value_name = "RUN.mcap", requires = "frame")]
    bag: Option<PathBuf>,
    /// With --bag: the sensor_msgs/msg/BatteryState topic (power = voltage × current).
    #[arg(long, value_name = "TOPIC", requires = "bag", conflicts_with_all = ["voltage_topic", "current_topic"])]
    power_topic: Option<String>,
    /// With --bag: a std_msgs/msg/Float32 or Float64 voltage topic (with --current-topic).
    #[arg(long, value_name = "TOPIC", requires_all = ["bag", "current_topic"])]
    voltage_topic: Option<String>,
    /// With --bag: a std_msgs/msg/Float32 or Float64 current topic (with --voltage-topic).
    #[arg(long, value_name = "TOPIC", requires_all = ["bag", "voltage_topic"])]
    current_topic: Option<String>,
    /// With --bag: the nav_msgs/msg/Odometry or geometry_msgs/msg/PoseStamped topic of the pose.
    #[arg(long, value_name = "TOPIC", requires = "bag", conflicts_with = "tf")]
    pose_topic: Option<String>,
    /// With --bag: the pose as the /tf transform PARENT → CHILD (e.g. `map,base_link`).
    #[arg(long, value_name = "PARENT,CHILD", requires = "bag")]
    tf: Option<String>,
    /// With --bag: stamp messages by their header (`header`, default; Float topics have none and
    /// use the log time) or by the bag's log time (`log`).
    #[arg(long, value_name = "CLOCK", default_value = "header", requires = "bag")]
    clock: String,
    /// With --bag: the sign of a discharging battery's current: `negative` (ROS's BatteryState
    /// convention, default) or `positive`.
    #[arg(long, value_name = "SIGN", default_value = "negative", requires = "bag")]
    discharge_current: String,
    /// Class map (CSV grid, PNG mask, ROS map YAML, or numpy `.npy`/`.npz`): gives the map's
    /// cells.
    #[arg(long, value_name = "C.(csv|png|yaml|npy|npz)")]
    classes: PathBuf,
    /// Palette for an RGB class PNG.
    #[arg(long, value_name = "P.csv")]
    palette: Option<PathBuf>,
    /// Elevation grid (CSV grid, GeoTIFF, or numpy `.npy`/`.npz`; metres): the gravity work is
    /// removed from the measurements.
    #[arg(long, value_name = "H.csv", requires = "mass_kg")]
    elevation: Option<PathBuf>,
    /// Robot mass, kg (with --elevation).
    #[arg(long, value_name = "M", requires = "elevation", allow_negative_numbers = true)]
    mass_kg: Option<f64>,
    /// Drivetrain efficiency η (with --elevation): the climb removed is m·g·Δh/η. The default 1
    /// removes method.md's gravity term m·g·Δh, the planner's; the robot's η recovers its
    /// flat-ground cost exactly.
    #[arg(long, value_name = "ETA", default_value_t = 1.0, requires = "elevation", allow_negative_numbers = true)]
    drivetrain_efficiency: f64,
    /// The log's positions are in the world frame of this ROS map (e.g. a pose in ROS's `map`
    /// frame); they are converted with its origin and yaw. The map must have the class map's
    /// shape and --cell-size as resolution (it may be the --classes file itself).
    #[arg(long, value_name = "MAP.yaml", conflicts_with = "geo_frame")]
    ros_frame: Option<PathBuf>,
    /// The log's positions are in the coordinate reference system of this georeferenced GeoTIFF
    /// (e.g. the DEM, in UTM metres); it must have the class map's shape and --cell-size as its
    /// pixel size.
    #[arg(long, value_name = "DEM.tif")]
    geo_frame: Option<PathBuf>,
    /// Side of a cell in metres.
    #[arg(long, value_name = "M", default_value_t = 1.0, allow_negative_numbers = true)]
    cell_size: f64,
    /// Samples further apart in time than this are a gap (not integrated), s.
    #[arg(long, value_name = "S", default_value_t = 2.0)]
    max_gap_s: f64,
    /// A visit of a cell shorter than this gives no measurement, m (default: 10% of a cell).
    #[arg(long, value_name = "M")]
    min_distance_m: Option<f64>,
    /// Output measurements CSV (x,y,energy).
    #[arg(long, value_name = "MEAS.csv")]
    out: PathBuf,
    #[command(flatten)]
    limits: crate::limits::CellLimit,
}

#[derive(Serialize)]
struct Row {
    x: usize,
    y: usize,
    energy: f64,
}

/// Reads `--bag` with the topic options.
fn read_bag(args: &MeasureArgs, bag: &std::path::Path) -> Result<Vec<terrawatt_energy::telemetry::Sample>> {
    use terrawatt_ros::{BagOptions, Clock, PoseSource, PowerSource};
    let power = match (&args.power_topic, &args.voltage_topic, &args.current_topic) {
        (Some(t), _, _) => PowerSource::Battery(t.clone()),
        (None, Some(v), Some(c)) => PowerSource::Separate { voltage: v.clone(), current: c.clone() },
        _ => bail!("--bag needs --power-topic (BatteryState) or --voltage-topic and --current-topic"),
    };
    let pose = match (&args.pose_topic, &args.tf) {
        (Some(t), _) => PoseSource::Topic(t.clone()),
        (None, Some(frames)) => {
            let (parent, child) =
                frames.split_once(',').with_context(|| format!("--tf {frames:?} is not PARENT,CHILD"))?;
            PoseSource::Tf { parent: parent.trim().to_owned(), child: child.trim().to_owned() }
        }
        (None, None) => bail!("--bag needs --pose-topic (Odometry or PoseStamped) or --tf PARENT,CHILD"),
    };
    let clock = match args.clock.as_str() {
        "header" => Clock::Header,
        "log" => Clock::Log,
        other => bail!("--clock {other:?} is not header or log"),
    };
    let discharge_negative = match args.discharge_current.as_str() {
        "negative" => true,
        "positive" => false,
        other => bail!("--discharge-current {other:?} is not negative or positive"),
    };
    let options = BagOptions { power, pose, clock, discharge_negative, max_gap_s: args.max_gap_s };
    let (samples, report) = terrawatt_ros::read_bag(bag, &options).context("reading --bag")?;
    eprintln!(
        "--bag {}: {} power samples, {} poses; {} samples without a pose (outside the poses or in a gap of them) and {} with a repeated time dropped",
        bag.display(),
        report.power_samples,
        report.poses,
        report.without_pose,
        report.duplicate_times
    );
    Ok(samples)
}

/// Runs `terrawatt measure`.
pub fn run(args: &MeasureArgs) -> Result<()> {
    crate::inputs::check_cell_size(args.cell_size)?;
    args.limits.apply();
    if !(args.max_gap_s.is_finite() && args.max_gap_s > 0.0) {
        bail!("--max-gap-s must be a positive number of seconds, got {}", args.max_gap_s);
    }
    if let Some(d) = args.min_distance_m
        && !(d.is_finite() && d >= 0.0)
    {
        bail!("--min-distance-m must be a number of metres >= 0, got {d}");
    }
    let inputs = [
        args.telemetry.as_ref(),
        args.bag.as_ref(),
        Some(&args.classes),
        args.palette.as_ref(),
        args.elevation.as_ref(),
        args.ros_frame.as_ref(),
        args.geo_frame.as_ref(),
    ];
    let mut outputs = Outputs::new(inputs.into_iter().flatten().map(PathBuf::as_path));
    outputs.plan(&args.out, "--out")?;
    let classes = crate::inputs::read_classes(&args.classes, args.palette.as_deref(), args.cell_size)?;
    let elevation = match (&args.elevation, args.mass_kg) {
        (Some(path), Some(mass)) => {
            if !(mass.is_finite() && mass > 0.0) {
                bail!("--mass-kg must be a positive number, got {mass}");
            }
            // The gravity correction interpolates heights: every cell needs one.
            let h = crate::inputs::elevation(path, args.cell_size)?.complete().context("--elevation")?;
            classes.check_same_shape(&h, "elevation").with_context(|| format!("--elevation {}", path.display()))?;
            if !(args.drivetrain_efficiency > 0.0 && args.drivetrain_efficiency <= 1.0) {
                bail!("--drivetrain-efficiency must be in (0, 1], got {}", args.drivetrain_efficiency);
            }
            Some((h, mass))
        }
        _ => None,
    };
    let gravity = elevation.as_ref().map(|(h, mass)| Gravity {
        elevation_m: h,
        mass_kg: *mass,
        drivetrain_efficiency: args.drivetrain_efficiency,
    });
    let mut samples = match (&args.telemetry, &args.bag) {
        (Some(csv), _) => read_telemetry_csv(csv).context("reading the robot log (--telemetry)")?,
        (None, Some(bag)) => read_bag(args, bag)?,
        (None, None) => bail!("give --telemetry LOG.csv or --bag RUN.mcap"),
    };
    if let Some(path) = &args.ros_frame {
        let ros = crate::inputs::ros_map(path, "--ros-frame", args.cell_size, Some(classes.shape()))?;
        let frame = ros.frame()?;
        for s in &mut samples {
            let p = frame.to_map([s.x_m, s.y_m].into());
            (s.x_m, s.y_m) = (p.x, p.y);
        }
    }
    if let Some(path) = &args.geo_frame {
        let g = crate::inputs::geo_frame(path, args.cell_size, classes.shape(), "the class map")?;
        let frame = g.frame(args.cell_size)?;
        for s in &mut samples {
            let p = frame.to_map([s.x_m, s.y_m].into());
            (s.x_m, s.y_m) = (p.x, p.y);
        }
    }
    let opts = TelemetryOptions {
        cell_size_m: args.cell_size,
        width: classes.width(),
        height: classes.height(),
        max_gap_s: args.max_gap_s,
        min_distance_m: args.min_distance_m.unwrap_or(0.1 * args.cell_size),
        gravity,
    };
    let m = measurements_from_telemetry(&samples, &opts)?;
    if let Some(bad) = m.measurements.iter().find(|me| !me.energy_j_per_m.is_finite()) {
        bail!("the measurement of cell {} is not finite; the log's values are out of range", bad.cell);
    }
    // A log that crosses no cell still gives a valid (empty) measurements file.
    output::write_csv_with_header(
        &mut outputs,
        &args.out,
        &["x", "y", "energy"],
        m.measurements.iter().map(|me| Row { x: me.cell.x, y: me.cell.y, energy: me.energy_j_per_m }),
    )?;
    outputs.commit()?;
    eprintln!(
        "{} measurements from {} samples; {:.1} J idle (stationary), {:.1} J outside the map",
        m.measurements.len(),
        samples.len(),
        m.idle_energy_j,
        m.outside_energy_j
    );
    Ok(())
}
