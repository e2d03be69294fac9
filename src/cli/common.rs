//! Arguments shared by several subcommands.
use std::path::PathBuf;

/// Which vehicle profile to use.
#[derive(clap::Args, Debug, Clone)]
pub struct VehicleArgs {
    /// Vehicle profiles file (the default is relative to the current directory: the repository
    /// root).
    #[arg(long, default_value = "config/vehicle.toml")]
    pub vehicle: PathBuf,
    /// Profile name (default: the file's `default`).
    #[arg(long)]
    pub profile: Option<String>,
}

impl VehicleArgs {
    /// Loads the selected profile.
    ///
    /// # Errors
    /// The file is missing or bad, or has no such profile; the message names the file and says
    /// which option sets it.
    pub fn load(&self) -> anyhow::Result<ccdrl_sitl::VehicleParams> {
        use anyhow::Context;
        crate::mission_setup::load_vehicle(&self.vehicle, self.profile.as_deref())
            .with_context(|| format!("vehicle profiles {} (--vehicle, --profile)", self.vehicle.display()))
    }
}

/// Parses "a,b,c,d" into four numbers.
pub fn parse_four(s: &str) -> Result<[f64; 4], String> {
    let v: Vec<f64> =
        s.split(',').map(|x| x.trim().parse::<f64>().map_err(|e| format!("`{x}`: {e}"))).collect::<Result<_, _>>()?;
    let arr: [f64; 4] =
        v.try_into().map_err(|v: Vec<f64>| format!("need 4 comma-separated numbers, got {}", v.len()))?;
    if arr.iter().any(|x| !x.is_finite()) {
        return Err("values must be finite".into());
    }
    Ok(arr)
}

/// Which controller, and where its policies are.
#[derive(clap::Args, Debug, Clone)]
pub struct ControllerArgs {
    /// Controller: pid, cascade, cascade:noff, single:K (K = 1..16), ccdrl, or a blend method (maxnorm, simplex,
    /// multilinear, nearest, slsqp) for cc-DRL with that blend.
    #[arg(long, default_value = "ccdrl")]
    pub controller: String,
    #[command(flatten)]
    pub with: ControllerOptsArgs,
}

/// The controllers' options: their policies, blend, compensation and gains.
#[derive(clap::Args, Debug, Clone)]
pub struct ControllerOptsArgs {
    /// Directory of the 16 mode policies (mode01.safetensors .. mode16.safetensors).
    #[arg(long, default_value = crate::catalog::DEFAULT_POLICIES)]
    pub policies: PathBuf,
    /// Blend method of `ccdrl` (default: the project's chosen default, see README).
    #[arg(long)]
    pub blend: Option<crate::weights::BlendMethod>,
    /// Fly without the latency and motor-lag compensation (`ccdrl_sitl::compensate`) around the controllers.
    #[arg(long)]
    pub no_compensation: bool,
    /// Gains TOML of `cascade` / `cascade:noff` (`ccdrl tune` writes one; default: built in).
    #[arg(long)]
    pub gains: Option<PathBuf>,
}

impl ControllerOptsArgs {
    /// The options `catalog::build` takes.
    pub fn opts(&self) -> crate::catalog::ControllerOpts {
        crate::catalog::ControllerOpts {
            policies: self.policies.clone(),
            blend: self.blend.unwrap_or(crate::catalog::DEFAULT_BLEND),
            compensation: !self.no_compensation,
            gains: self.gains.clone(),
            ..Default::default()
        }
    }
}

impl ControllerArgs {
    /// The options `catalog::build` takes.
    pub fn opts(&self) -> crate::catalog::ControllerOpts {
        self.with.opts()
    }

    /// Builds the named controller.
    pub fn build(
        &self,
        params: &ccdrl_sitl::VehicleParams,
    ) -> anyhow::Result<Box<dyn ccdrl_sitl::controller::Controller>> {
        Ok(crate::catalog::build(&self.controller, params, &self.opts())?)
    }
}
