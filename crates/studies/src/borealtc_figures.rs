//! The figures of `results/borealtc/` (`terrawatt data borealtc`), drawn from the dataset's
//! metres.

use anyhow::Result;
use terrawatt_borealtc::{Metre, class_noise};

/// The figures of `results/borealtc/`: `qq.png` (each class's metres, standardised by its mean
/// and std, against Gaussian quantiles: a Gaussian lies on the diagonal) and `acf.png` (the
/// autocorrelation at metre lags 1–20). Returned as `(file name, PNG)`.
pub fn figures(metres: &[Metre]) -> Result<Vec<(&'static str, Vec<u8>)>> {
    let noise = class_noise(metres);
    let mut qq = Vec::new();
    for c in &noise {
        let mut v: Vec<f64> =
            metres.iter().filter(|m| m.class == c.class).map(|m| (m.energy_j_per_m - c.mean) / c.std).collect();
        v.sort_by(f64::total_cmp);
        #[allow(clippy::cast_precision_loss, reason = "counts")]
        let n = v.len() as f64;
        #[allow(clippy::cast_precision_loss, reason = "ranks")]
        let points =
            v.iter().enumerate().map(|(i, &z)| (terrawatt_nav::normal_quantile((i as f64 + 0.5) / n), z)).collect();
        qq.push((format!("{} (excess kurtosis {:.1})", c.class, c.excess_kurtosis), points));
    }
    let diagonal = [(-3.5, -3.5), (3.5, 3.5)];
    let qq_png = terrawatt_figures::line_plot(
        "BorealTC energy per metre against a Gaussian (QQ)",
        "Gaussian quantile",
        "standardised J/m",
        &qq,
        Some(&diagonal),
        true,
    )?;
    #[allow(clippy::cast_precision_loss, reason = "lags")]
    let acf: Vec<(String, Vec<(f64, f64)>)> = noise
        .iter()
        .map(|c| (c.class.clone(), c.acf.iter().enumerate().map(|(k, &r)| ((k + 1) as f64, r)).collect()))
        .collect();
    let zero = [(1.0, 0.0), (20.0, 0.0)];
    let acf_png = terrawatt_figures::line_plot(
        "BorealTC energy per metre: autocorrelation along straight stretches",
        "lag (metres)",
        "autocorrelation",
        &acf,
        Some(&zero),
        false,
    )?;
    Ok(vec![("qq.png", qq_png), ("acf.png", acf_png)])
}
