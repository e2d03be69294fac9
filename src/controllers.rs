//! Builds a controller from its name (`pid`, ...), the names used by `--controller` and TOML.
use anyhow::{bail, Result};
use ccdrl_sitl::controller::Controller;
use ccdrl_sitl::pid::{GeometricPid, PidGains};
use ccdrl_sitl::VehicleParams;

/// The controller named `spec` for vehicle `params`.
///
/// # Errors
/// An unknown name, or a controller whose files cannot be loaded.
pub fn build(spec: &str, params: &VehicleParams) -> Result<Box<dyn Controller>> {
    match spec {
        "pid" => Ok(Box::new(GeometricPid::new(*params, PidGains::default()))),
        other => bail!("unknown controller `{other}`; known: pid"),
    }
}
