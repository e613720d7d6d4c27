//! Where a terrawatt map lies in the ROS world frame.

use terrawatt_terrain::{Cell, MapFrame, cell_centre_m};

use crate::error::{Error, Result};

/// Where a map lies in the ROS world frame: its cell size and the world pose `(x, y, yaw)` of
/// the lower-left corner of its lower-left cell (a map_server origin).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridPlacement {
    /// Metres per cell.
    pub resolution_m: f64,
    /// World pose of the lower-left corner.
    pub origin: (f64, f64, f64),
    /// Rows of the map (to flip terrawatt's rows, which run down, into ROS's, which run up).
    pub height: usize,
}

impl GridPlacement {
    /// The map frame's placement in the world ([`MapFrame::ros`]).
    pub fn frame(&self) -> Result<MapFrame> {
        #[allow(clippy::cast_precision_loss, reason = "map sizes are far below 2^52")]
        MapFrame::ros(self.origin, self.height as f64 * self.resolution_m).map_err(Error::Frame)
    }

    /// The world positions of cells' centres.
    pub fn cell_centres(&self, cells: &[Cell]) -> Result<Vec<(f64, f64)>> {
        let frame = self.frame()?;
        Ok(cells
            .iter()
            .map(|&cell| {
                let p = frame.to_world(cell_centre_m(cell, self.resolution_m));
                (p.x, p.y)
            })
            .collect())
    }

    /// The world position of one cell's centre.
    pub fn cell_centre(&self, cell: Cell) -> Result<(f64, f64)> {
        let p = self.frame()?.to_world(cell_centre_m(cell, self.resolution_m));
        Ok((p.x, p.y))
    }
}
