//! Fits a GP to energy measurements and predicts a map with `terrawatt-gp` as the only
//! dependency (`cargo run -p example-gp-fit`).

use terrawatt_gp::{Gp, GpError, Hyperparameters};

#[allow(clippy::print_stdout, reason = "an example program prints its result")]
fn main() -> Result<(), GpError> {
    let hyper = Hyperparameters { mean: 40.0, signal_std: 8.0, length_scale_m: 3.0, offset_std: 0.0 };
    let mut gp = Gp::new(hyper, 1.5)?;
    // Energy per metre measured at four cell centres along a drive (metres, J/m).
    gp.add(
        &[
            terrawatt_gp::Point::new(0.5, 0.5),
            terrawatt_gp::Point::new(1.5, 0.5),
            terrawatt_gp::Point::new(2.5, 1.5),
            terrawatt_gp::Point::new(3.5, 2.5),
        ],
        &[52.0, 50.5, 47.0, 45.5],
    )?;
    let at = gp.predict(&[terrawatt_gp::Point::new(2.0, 1.0), terrawatt_gp::Point::new(20.0, 20.0)]);
    let map = gp.predict_mean_lattice(&[0.5, 1.5, 2.5, 3.5], &[0.5, 1.5, 2.5]); // 3 rows × 4 columns
    println!(
        "near the drive {:.2} ± {:.2} J/m; far away {:.2} J/m (the prior)",
        at.mean[0],
        at.variance[0].sqrt(),
        at.mean[1]
    );
    println!("map {:?}: {map:.2}", map.dim());
    Ok(())
}
