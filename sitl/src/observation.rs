//! The one function that builds the 12-dim observation (the paper's eq. 6). The training
//! environment, the in-process flight and the MAVLink service all call [`observe`].
use crate::frames::{euler_rates, euler_zyx};
use crate::state::State;
use crate::trajectory::RefPoint;

/// Length of the observation vector.
pub const OBS_DIM: usize = 12;

/// s = [p - p_ref, (phi, theta, psi), v - v_ref, (phi', theta', psi')] (eq. 6, MODEL.md):
/// world ENU errors in m and m/s, ZYX Euler angles wrapped to [-pi, pi], Euler rates in rad/s.
pub fn observe(state: &State, r: &RefPoint) -> [f64; OBS_DIM] {
    let e = euler_zyx(&state.q);
    let er = euler_rates(&e, &state.w);
    let dp = state.p - r.p;
    let dv = state.v - r.v;
    [dp.x, dp.y, dp.z, e[0], e[1], e[2], dv.x, dv.y, dv.z, er[0], er[1], er[2]]
}
