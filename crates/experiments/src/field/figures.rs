//! The field test's figures: each pair's trajectories on the farm.

use anyhow::Result;
use terrawatt_terrain::ClassId;

use super::run::{Field, FieldRun};
use crate::Method;

/// Draws one figure per pair, returned as `(file name, PNG)` (`field-<pair>.png`, spaces as
/// dashes): the map with the shortest path (green), ours (red) and the optimum (light blue),
/// and the J/m measured along each, like the paper's field figure.
pub fn field_figures(field: &Field, runs: &[FieldRun]) -> Result<Vec<(String, Vec<u8>)>> {
    use terrawatt_figures::RGBColor;
    let colour_of = |c: ClassId| -> RGBColor {
        field
            .palette
            .as_ref()
            .and_then(|p| p.entries().iter().find(|e| e.class == c))
            .map_or(RGBColor(128, 128, 128), |e| RGBColor(e.r, e.g, e.b))
    };
    let colours = |m: Method| match m {
        Method::Ours => RGBColor(220, 20, 20),
        Method::Shortest => RGBColor(20, 200, 20),
        _ => RGBColor(0, 200, 255),
    };
    // One legend row per class of the map: its palette name (or id), and whether the robot may
    // enter it.
    let legend: Vec<(String, RGBColor)> = field
        .world
        .map
        .classes_present()
        .iter()
        .map(|&c| {
            let name = field
                .palette
                .as_ref()
                .and_then(|p| p.entries().iter().find(|e| e.class == c))
                .and_then(|e| e.name.clone())
                .unwrap_or_else(|| format!("class {c}"));
            let blocked = if field.world.map.impassable_classes().contains(&c) { " (impassable)" } else { "" };
            (format!("{name}{blocked}"), colour_of(c))
        })
        .collect();
    let mut written = Vec::new();
    for run in runs {
        let labels: Vec<String> = run
            .trajectories
            .iter()
            .map(|t| format!("{}: {:.1} m, {:.0} J", t.method.name(), t.episode.length_m, t.logged_energy_j))
            .collect();
        // Ours on top.
        let mut order: Vec<usize> = (0..run.trajectories.len()).collect();
        order.sort_by_key(|&i| run.trajectories[i].method != Method::Ours);
        let traces: Vec<(terrawatt_figures::Trace<'_>, &[(f64, f64)])> = order
            .iter()
            .map(|&i| {
                let t = &run.trajectories[i];
                (
                    terrawatt_figures::Trace { label: &labels[i], cells: &t.episode.cells, colour: colours(t.method) },
                    t.profile.as_slice(),
                )
            })
            .collect();
        let file = format!("field-{}.png", run.spec.file_stem());
        let title = format!(
            "{} {}: ours saves {:.1}% against the shortest path",
            field.file.name,
            run.spec.name,
            run.saved_percent()
        );
        let map = &field.world.map;
        written.push((
            file,
            terrawatt_figures::field_figure(&title, map.classes(), map.cell_size_m(), &colour_of, &legend, &traces)?,
        ));
    }
    Ok(written)
}
