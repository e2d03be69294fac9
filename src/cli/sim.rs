//! `ccdrl sim`: an open-loop flight from rest at the origin, level, with fixed rotor speeds and
//! arm setpoints; writes one CSV row every 0.01 s.
use super::common::{parse_four, VehicleArgs};
use anyhow::{bail, Context, Result};
use ccdrl_sitl::stepper::{Course, Stepper};
use ccdrl_sitl::trajectory::Reference;
use ccdrl_sitl::wind::Wind;
use ccdrl_sitl::{Command, State, Vehicle};
use nalgebra::Vector3;
use std::io::Write;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Arm lengths (setpoints) L1,L2,L3,L4 in m; the arms start there.
    #[arg(long, value_parser = parse_four)]
    pub arms: [f64; 4],
    /// Rotor speeds n1,n2,n3,n4 in rad/s, held for the whole flight.
    #[arg(long, value_parser = parse_four)]
    pub rotors: [f64; 4],
    /// Flight time, s.
    #[arg(long, default_value_t = 2.0)]
    pub duration: f64,
    /// Output CSV.
    #[arg(long, default_value = "traj.csv")]
    pub out: PathBuf,
    #[command(flatten)]
    pub vehicle: VehicleArgs,
}

pub fn run(a: Args) -> Result<()> {
    let p = a.vehicle.load()?;
    if !(a.duration.is_finite() && a.duration > 0.0 && a.duration <= 3600.0) {
        bail!("--duration must be in (0, 3600] s, got {}", a.duration);
    }
    for (i, l) in a.arms.iter().enumerate() {
        if *l < p.l_min || *l > p.l_max {
            bail!("--arms: L{} = {l} m is outside [{}, {}]", i + 1, p.l_min, p.l_max);
        }
    }
    for (i, n) in a.rotors.iter().enumerate() {
        if *n < 0.0 || *n > p.n_max {
            bail!("--rotors: n{} = {n} rad/s is outside [0, {}]", i + 1, p.n_max);
        }
    }
    let mut v = Vehicle::new(p, State::at_rest(Vector3::zeros()), a.arms);
    v.rotors = a.rotors;
    // Through the one stepper (its ground plane at z = -1.5 m stops a falling vehicle); the
    // reference is only used for scoring, which this open-loop tool does not print.
    let course = Course::open(Reference::Hover { position: [0.0; 3] }, usize::MAX);
    let mut st = Stepper::new(v, course, Wind::calm());
    let cmd = Command { rotors: a.rotors, arm_setpoints: a.arms };
    let per_row = (0.01 / p.physics_dt).round().max(1.0) as usize;
    let steps = (a.duration / p.physics_dt).round() as usize;
    let file = std::fs::File::create(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let mut w = std::io::BufWriter::new(file);
    writeln!(w, "t,x,y,z,vx,vy,vz,qw,qx,qy,qz,p,q,r,l1,l2,l3,l4")?;
    let mut row = |v: &Vehicle, k: usize| -> std::io::Result<()> {
        let s = &v.state;
        let t = k as f64 * p.physics_dt;
        writeln!(
            w,
            "{t:.4},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            s.p.x,
            s.p.y,
            s.p.z,
            s.v.x,
            s.v.y,
            s.v.z,
            s.q.w,
            s.q.i,
            s.q.j,
            s.q.k,
            s.w.x,
            s.w.y,
            s.w.z,
            v.arms[0],
            v.arms[1],
            v.arms[2],
            v.arms[3]
        )
    };
    row(&st.vehicle, 0)?;
    for k in 1..=steps {
        st.advance(&cmd, p.physics_dt);
        if k % per_row == 0 {
            row(&st.vehicle, k)?;
        }
    }
    w.flush().with_context(|| format!("writing {}", a.out.display()))?;
    eprintln!("wrote {} ({} s, {} rows)", a.out.display(), a.duration, steps / per_row + 1);
    Ok(())
}
