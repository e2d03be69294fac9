//! The sweep file (`config/scenarios/*.toml`): missions x controllers x perturbation cells x
//! seeds, or a Monte Carlo of seeded initial conditions. Every cell is a named partial
//! [`Scenario`] (MODEL.md "The ground, uncertainty and disturbances") laid over the optional
//! `[base]`; the format is documented in `src/scenarios/mod.rs`.
use super::ScenarioError;
use crate::autopilot::limits::{failsafe_section, LimitError};
use crate::autopilot::Tunables;
use crate::catalog::ControllerOpts;
use ccdrl_sitl::config_file::{load, resolve, ConfigFile};
use ccdrl_sitl::error::ConfigError;
use ccdrl_sitl::mission::{ArmPlan, Mission};
use ccdrl_sitl::scenario::{GroundSpec, InitialSpec, PlantSpec, Scenario, SensorSpec, WindSpec};
use ccdrl_sitl::VehicleParams;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    name: String,
    #[serde(default)]
    description: String,
    missions: Vec<PathBuf>,
    controllers: Vec<String>,
    seeds: Option<usize>,
    #[serde(default)]
    seed: u64,
    base: Option<toml::Table>,
    #[serde(default)]
    failsafe: FailsafeSpec,
    monte_carlo: Option<MonteCarloSpec>,
    #[serde(default)]
    cell: Vec<toml::Table>,
}

/// The companion's divergence aborts during the sweep: the service's `[failsafe]` keys
/// (`crate::autopilot::limits::PARAMS`, the FS_* parameters, checked against their ranges), and
/// `enabled = false` for no divergence abort at all (every controller flies alone to the end).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default)]
pub struct FailsafeSpec {
    /// `false`: no divergence abort at all.
    pub enabled: bool,
    /// The FS_* values the sweep sets, by `[failsafe]` key (the rest keep their defaults).
    #[serde(flatten)]
    pub limits: BTreeMap<String, f64>,
}

impl Default for FailsafeSpec {
    fn default() -> Self {
        Self { enabled: true, limits: BTreeMap::new() }
    }
}

impl FailsafeSpec {
    /// The tunables the flights use.
    ///
    /// # Errors
    /// A key or value its declaration refuses.
    pub fn tunables(&self) -> Result<Tunables, LimitError> {
        let mut t = Tunables::defaults();
        if !self.enabled {
            (t.max_tilt, t.max_rate, t.crash_distance) = (f64::INFINITY, f64::INFINITY, f64::INFINITY);
            return Ok(t);
        }
        for (p, v) in failsafe_section(&self.limits)? {
            t.set(p, v);
        }
        Ok(t)
    }

    fn validate(&self, file: &Path) -> Result<(), ConfigError> {
        self.tunables().map(|_| ()).map_err(|e| ConfigError::invalid(file, &e.key, e.reason))
    }
}

/// How a Monte Carlo case draws its attitude.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AttitudeDraw {
    /// Uniform on SO(3) (Shoemake's method).
    #[default]
    Uniform,
    /// The cell's attitude, not drawn.
    Fixed,
}

/// N cases, each with its own derived seed and a drawn initial condition.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MonteCarloSpec {
    /// Number of cases per cell.
    pub cases: usize,
    /// The attitude distribution.
    #[serde(default)]
    pub attitude: AttitudeDraw,
    /// Body rates uniform in [-max_rate, max_rate] per axis, rad/s (0: the cell's rates).
    #[serde(default)]
    pub max_rate: f64,
}

/// One mission of the sweep, its arm plan planned once.
#[derive(Debug, Clone)]
pub struct SweepMission {
    pub path: PathBuf,
    pub mission: Mission,
    pub plan: ArmPlan,
}

/// One perturbation cell: a named scenario (its seed set per flight).
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    pub name: String,
    pub scenario: Scenario,
    /// Noise, gusts or a Monte Carlo draw: flown with several seeds.
    pub random: bool,
    /// Flights of this cell per mission and controller (seeds, or Monte Carlo cases).
    pub runs: usize,
}

/// A loaded, validated sweep.
#[derive(Debug, Clone)]
pub struct Sweep {
    pub file: PathBuf,
    pub name: String,
    pub description: String,
    pub seed: u64,
    pub missions: Vec<SweepMission>,
    pub controllers: Vec<String>,
    pub cells: Vec<Cell>,
    pub monte_carlo: Option<MonteCarloSpec>,
    pub tunables: Tunables,
    /// The nominal profile the controllers believe.
    pub params: VehicleParams,
    pub controller_opts: ControllerOpts,
}

/// The sections a cell (or `[base]`) may set, checked one by one so errors name the key.
fn check_section(file: &Path, at: &str, key: &str, v: &toml::Value) -> Result<(), ConfigError> {
    let r = match key {
        "plant" => v.clone().try_into::<PlantSpec>().map(drop),
        "sensor" => v.clone().try_into::<SensorSpec>().map(drop),
        "wind" => v.clone().try_into::<WindSpec>().map(drop),
        "initial" => v.clone().try_into::<InitialSpec>().map(drop),
        "ground" => v.clone().try_into::<GroundSpec>().map(drop),
        "seed" => {
            return Err(ConfigError::invalid(
                file,
                format!("{at}.seed"),
                "seeds are derived per flight from the top-level `seed`",
            ))
        }
        _ => {
            return Err(ConfigError::invalid(
                file,
                format!("{at}.{key}"),
                "unknown key; a cell has `name`, `seeds`, `plant`, `sensor`, `wind`, `initial`, `ground`",
            ))
        }
    };
    r.map_err(|e| ConfigError::invalid(file, format!("{at}.{key}"), e.message().trim().to_string()))
}

/// `over` laid onto `under`, tables merged key by key.
fn overlay(under: &toml::Table, over: &toml::Table) -> toml::Table {
    let mut t = under.clone();
    for (k, v) in over {
        let merged = match (t.get(k), v) {
            (Some(toml::Value::Table(a)), toml::Value::Table(b)) => toml::Value::Table(overlay(a, b)),
            _ => v.clone(),
        };
        t.insert(k.clone(), merged);
    }
    t
}

/// A name usable in file names and tables.
fn check_name(file: &Path, key: &str, name: &str) -> Result<(), ConfigError> {
    if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c)) {
        return Err(ConfigError::invalid(file, key, format!("`{name}`: use letters, digits, `_`, `-` or `.`")));
    }
    Ok(())
}

fn duplicate<'a>(names: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let mut seen = std::collections::HashSet::new();
    names.into_iter().find(|n| !seen.insert(*n))
}

/// A scenario with random draws (MODEL.md: per-sample sensor and rotor-telemetry noise,
/// Gauss-Markov gusts).
pub fn is_random(s: &Scenario) -> bool {
    let n = &s.sensor;
    n.sigma_p > 0.0
        || n.sigma_v > 0.0
        || n.sigma_att > 0.0
        || n.sigma_w > 0.0
        || n.sigma_n > 0.0
        || s.wind.sigma_g > 0.0
}

/// Sweep files load through the one loader: the checks that need no vehicle, and `missions`
/// relative to the file's folder.
impl ConfigFile for SweepFile {
    type Context = ();
    fn validate(&self, file: &Path, _: &()) -> Result<(), ConfigError> {
        check_name(file, "name", &self.name)?;
        self.failsafe.validate(file)?;
        if self.missions.is_empty() {
            return Err(ConfigError::invalid(file, "missions", "list at least one mission file"));
        }
        if self.controllers.is_empty() {
            return Err(ConfigError::invalid(file, "controllers", "list at least one controller"));
        }
        if let Some(c) = duplicate(self.controllers.iter().map(String::as_str)) {
            return Err(ConfigError::invalid(file, "controllers", format!("`{c}` is listed twice")));
        }
        match (&self.monte_carlo, self.seeds) {
            (Some(_), Some(_)) => {
                let why = "a Monte Carlo sweep has `monte_carlo.cases`, not `seeds`";
                return Err(ConfigError::invalid(file, "seeds", why));
            }
            (None, Some(0)) => return Err(ConfigError::invalid(file, "seeds", "must be >= 1")),
            (Some(mc), _) if mc.cases == 0 => {
                return Err(ConfigError::invalid(file, "monte_carlo.cases", "must be >= 1"))
            }
            (Some(mc), _) if !(mc.max_rate.is_finite() && mc.max_rate >= 0.0) => {
                return Err(ConfigError::invalid(file, "monte_carlo.max_rate", "must be a finite number >= 0"))
            }
            _ => {}
        }
        Ok(())
    }

    fn resolve_paths(&mut self, dir: &Path) {
        for p in &mut self.missions {
            resolve(dir, p);
        }
    }
}

impl Sweep {
    /// Reads and validates `file`; missions are relative to the file's folder, controllers are
    /// built once here so that a bad name or policy fails before any flight.
    ///
    /// # Errors
    /// Unreadable file, bad TOML, unknown keys or out-of-range values, naming the file and key.
    pub fn load(file: &Path, params: &VehicleParams, opts: &ControllerOpts) -> Result<Sweep, ScenarioError> {
        let f: SweepFile = load(file)?;
        for (i, c) in f.controllers.iter().enumerate() {
            crate::catalog::build(super::oracle::split(c).0, params, opts)
                .map_err(|e| ConfigError::invalid(file, format!("controllers[{i}]"), format!("{e:#}")))?;
        }
        let mut missions = Vec::new();
        for path in &f.missions {
            let path = path.clone();
            let mission = crate::mission_setup::load_mission(&path, params)
                .map_err(|cause| ScenarioError::Mission { file: file.to_path_buf(), cause })?;
            let plan = crate::mission_setup::plan_arms(&mission, params)?;
            missions.push(SweepMission { path, mission, plan });
        }
        if let Some(m) = duplicate(missions.iter().map(|m| m.mission.name.as_str())) {
            return Err(ConfigError::invalid(file, "missions", format!("two missions are named `{m}`")).into());
        }
        let base = f.base.unwrap_or_default();
        for (k, v) in &base {
            check_section(file, "base", k, v)?;
        }
        let raw_cells = if f.cell.is_empty() {
            vec![toml::Table::from_iter([("name".to_string(), toml::Value::from("nominal"))])]
        } else {
            f.cell
        };
        let mut cells = Vec::new();
        for (i, mut raw) in raw_cells.into_iter().enumerate() {
            let at = format!("cell[{i}]");
            let name = match raw.remove("name") {
                Some(toml::Value::String(s)) if !s.trim().is_empty() => s,
                _ => return Err(ConfigError::invalid(file, format!("{at}.name"), "every cell needs a name").into()),
            };
            let seeds = match raw.remove("seeds") {
                None => None,
                Some(toml::Value::Integer(n)) if n >= 1 => Some(n as usize),
                Some(v) => {
                    let why = format!("(cell `{name}`) must be an integer >= 1, got {v}");
                    return Err(ConfigError::invalid(file, format!("{at}.seeds"), why).into());
                }
            };
            for (k, v) in &raw {
                check_section(file, &at, k, v).map_err(|e| with_cell(e, &name))?;
            }
            let scenario: Scenario = toml::Value::Table(overlay(&base, &raw))
                .try_into()
                .map_err(|e| ConfigError::invalid(file, &at, format!("(cell `{name}`) {}", e.message().trim())))?;
            scenario.validate(file).map_err(|e| with_cell(prefix(e, &at), &name))?;
            let random = f.monte_carlo.is_some() || is_random(&scenario);
            if seeds.is_some() && !random {
                let why = format!("(cell `{name}`) the cell has no noise or gusts: it is flown once");
                return Err(ConfigError::invalid(file, format!("{at}.seeds"), why).into());
            }
            let runs = match &f.monte_carlo {
                Some(mc) => mc.cases,
                None if random => seeds.or(f.seeds).unwrap_or(1),
                None => 1,
            };
            cells.push(Cell { name, scenario, random, runs });
        }
        if let Some(c) = duplicate(cells.iter().map(|c| c.name.as_str())) {
            return Err(ConfigError::invalid(file, "cell", format!("two cells are named `{c}`")).into());
        }
        Ok(Sweep {
            file: file.to_path_buf(),
            name: f.name,
            description: f.description,
            seed: f.seed,
            missions,
            controllers: f.controllers,
            cells,
            monte_carlo: f.monte_carlo,
            tunables: f.failsafe.tunables().map_err(|e| ConfigError::invalid(file, &e.key, e.reason))?,
            params: *params,
            controller_opts: opts.clone(),
        })
    }

    /// "grid" or "monte_carlo", as the JSON lines say.
    pub fn kind(&self) -> &'static str {
        if self.monte_carlo.is_some() {
            "monte_carlo"
        } else {
            "grid"
        }
    }
}

/// A scenario error's key prefixed with the cell's place in the file.
fn prefix(e: ConfigError, at: &str) -> ConfigError {
    match e {
        ConfigError::Invalid { file, key, reason } => ConfigError::Invalid { file, key: format!("{at}.{key}"), reason },
        other => other,
    }
}

/// The cell's name put in front of the reason.
fn with_cell(e: ConfigError, name: &str) -> ConfigError {
    match e {
        ConfigError::Invalid { file, key, reason } => {
            ConfigError::Invalid { file, key, reason: format!("(cell `{name}`) {reason}") }
        }
        other => other,
    }
}
