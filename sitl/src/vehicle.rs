//! The simulated morphing quadrotor: state, arm actuators, rotors and the control-interval step.
use crate::dynamics::{rk4_step, ArmMotion, Integrand, MassCache};
use crate::mass::{hub_inertia, mass_props, MassProps, ARM_DIRS};
use crate::mixer::Mixer;
use crate::params::VehicleParams;
use crate::state::State;
use nalgebra::{Matrix3, Vector3};

/// What the controller side commands for one control interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// Rotor speed commands, rad/s (clamped to [0, n_max] when applied).
    pub rotors: [f64; 4],
    /// Arm length setpoints, m (clamped to [l_min, l_max] when applied).
    pub arm_setpoints: [f64; 4],
}

/// The vehicle: rigid-body state plus actuator states. A step never fails; non-finite input is
/// treated as zero rotor speed / the current arm length.
#[derive(Debug, Clone)]
pub struct Vehicle {
    pub params: VehicleParams,
    pub state: State,
    /// Actual arm lengths, m.
    pub arms: [f64; 4],
    /// Actual rotor speeds, rad/s.
    pub rotors: [f64; 4],
    /// Simulation time, s.
    pub t: f64,
    /// External world-frame force on the CoM (wind), N, held over each physics step.
    pub f_ext: Vector3<f64>,
    j_hub: Matrix3<f64>,
    cache: MassCache,
}

/// Hold-still rotor speeds (rad/s) at level attitude for arm lengths `arms`: the mixer's answer
/// to thrust m g with zero torque.
pub fn hover_speeds(p: &VehicleParams, arms: &[f64; 4]) -> [f64; 4] {
    let props = mass_props(p, &hub_inertia(p), arms);
    Mixer::new(p, &props).speeds(p.mass * p.gravity, &Vector3::zeros())
}

impl Vehicle {
    /// A vehicle at `state` with arms at `arms` and rotors at the hold-still speeds.
    pub fn new(params: VehicleParams, state: State, arms: [f64; 4]) -> Self {
        let arms = arms.map(|l| l.clamp(params.l_min, params.l_max));
        let j_hub = hub_inertia(&params);
        Vehicle {
            rotors: hover_speeds(&params, &arms),
            cache: MassCache::new(&params, &j_hub, &arms),
            params,
            state,
            arms,
            t: 0.0,
            f_ext: Vector3::zeros(),
            j_hub,
        }
    }

    /// Mass properties at the current arm lengths.
    pub fn mass_props(&self) -> MassProps {
        mass_props(&self.params, &self.j_hub, &self.arms)
    }

    /// One control interval (`control_dt`) with `cmd` held, at the fixed physics step.
    pub fn step(&mut self, cmd: &Command) {
        self.step_with(cmd, |_| {});
    }

    /// Like [`Vehicle::step`], calling `f` after every physics step (for collision checks and logs).
    pub fn step_with(&mut self, cmd: &Command, mut f: impl FnMut(&Vehicle)) {
        let h = self.params.physics_dt;
        for _ in 0..self.params.substeps() {
            self.substep(cmd, h);
            f(self);
        }
    }

    /// Advances by an arbitrary `dt` (real-time simulation) in equal steps no longer than physics_dt.
    pub fn advance(&mut self, cmd: &Command, dt: f64) {
        if dt.is_nan() || dt <= 0.0 {
            return;
        }
        let n = (dt / self.params.physics_dt).ceil().max(1.0) as usize;
        for _ in 0..n {
            self.substep(cmd, dt / n as f64);
        }
    }

    /// One physics step of length `h` with `cmd` held (the unit every stepping path is built from).
    pub fn substep(&mut self, cmd: &Command, h: f64) {
        let p = &self.params;
        let n_cmd = cmd.rotors.map(|n| if n.is_finite() { n.clamp(0.0, p.n_max) } else { 0.0 });
        let sp: [f64; 4] = std::array::from_fn(|i| {
            let s = cmd.arm_setpoints[i];
            if s.is_finite() {
                s.clamp(p.l_min, p.l_max)
            } else {
                self.arms[i]
            }
        });
        // An arm reaching its setpoint is a kink in l(t); the RK4 step is split there so the
        // moving-mass terms stay 4th-order accurate (event location).
        let snap = 1e-9 * p.arm_rate * h;
        let mut left = h;
        while left > 0.0 {
            for i in 0..4 {
                if (self.arms[i] - sp[i]).abs() <= snap {
                    self.arms[i] = sp[i];
                }
            }
            let motion = ArmMotion { l0: self.arms, sp, rate: p.arm_rate };
            let step = (0..4)
                .map(|i| (sp[i] - self.arms[i]).abs() / p.arm_rate)
                .filter(|s| *s > 0.0 && *s < left)
                .fold(left, f64::min);
            let x = Integrand { state: self.state, rotors: self.rotors };
            let next = rk4_step(p, &self.j_hub, &mut self.cache, &x, &n_cmd, &motion, &self.f_ext, step);
            self.state = next.state;
            self.rotors = next.rotors;
            self.arms = motion.at(step).0;
            left = if step < left { left - step } else { 0.0 };
        }
        self.t += h;
    }

    /// Rotor centres and the hub centre in the world frame (for collisions): hub = p - R c,
    /// rotor i = p + R (r_i - c).
    pub fn geometry_world(&self) -> ([Vector3<f64>; 4], Vector3<f64>) {
        crate::world::airframe_spheres(&self.cache_props(), &self.state.p, &self.state.q)
    }

    fn cache_props(&self) -> MassProps {
        mass_props(&self.params, &self.j_hub, &self.arms)
    }

    /// Arm direction unit vectors in FLU (PX4 quad-X order).
    pub fn arm_dirs() -> [Vector3<f64>; 4] {
        ARM_DIRS.map(Vector3::from)
    }
}
