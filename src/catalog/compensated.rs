//! The compensation around a built law (`ccdrl_sitl::compensate`), and the gust oracle's
//! variant of [`super::build`] (issue 21 item 4).
use super::{build_law, CatalogError, ControllerOpts};
use ccdrl_sitl::compensate::Compensated;
use ccdrl_sitl::controller::Controller;
use ccdrl_sitl::oracle::{GustFeedforward, TrueGusts};
use ccdrl_sitl::VehicleParams;

/// `spec` as [`super::build`] makes it, told the flight's true `gusts`: an oracle (issue 21 item 4). An
/// error-state policy is told them through its companion, in place of the estimate it is shown
/// as part of gravity (`ccdrl_sitl::gravity_frame`); any other controller through the reference
/// acceleration (`ccdrl_sitl::oracle::GustFeedforward`, outside the compensation).
///
/// # Errors
/// As [`super::build`].
pub fn build_told_gusts(
    spec: &str,
    params: &VehicleParams,
    opts: &ControllerOpts,
    gusts: TrueGusts,
) -> Result<Box<dyn Controller>, CatalogError> {
    let c = build_law(spec, params, opts)?;
    if c.sees_disturbance_as_gravity() && opts.compensation {
        return Ok(compensated(spec, c, params, opts, Some(gusts)));
    }
    Ok(Box::new(GustFeedforward::told(compensated(spec, c, params, opts, None), gusts)))
}

/// The law `c` inside the compensation (all but `recovery`, which has its own lag handling),
/// told `gusts` when an oracle.
pub(super) fn compensated(
    spec: &str,
    c: Box<dyn Controller>,
    params: &VehicleParams,
    opts: &ControllerOpts,
    gusts: Option<TrueGusts>,
) -> Box<dyn Controller> {
    if !opts.compensation || spec == "recovery" {
        return c;
    }
    let comp = Compensated::new(c, *params).with_sensor_noise(&opts.sensor_noise);
    match gusts {
        Some(g) => Box::new(comp.with_true_gusts(g)),
        None => Box::new(comp),
    }
}
