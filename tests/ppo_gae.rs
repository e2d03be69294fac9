//! GAE (eq. 22) on a hand-computed sequence: a crash is terminal (no bootstrap, the sum stops),
//! a time limit is a truncation (bootstrap with V(final_obs), the sum stops), and a running
//! step at the rollout's end bootstraps with the value of the next observation.
use ccdrl::ppo::gae::gae;

#[test]
fn crash_is_terminal_and_time_limit_bootstraps_from_the_final_observation() {
    let (gamma, lambda) = (0.9, 0.5);
    // t0 running; t1 crash; t2 time limit with V(final_obs) = 4; t3 running, V(next) = 2.
    let rewards = [1.0, 0.5, 2.0, -1.0];
    let values = [2.0, 3.0, 1.0, 0.5];
    let next_value = [3.0, 0.0, 4.0, 2.0];
    let cont = [true, false, false, true];
    let mut adv = [0.0; 4];
    gae(&rewards, &values, &next_value, &cont, gamma, lambda, &mut adv);
    // By hand: d3 = -1 + 0.9*2 - 0.5 = 0.3;  d2 = 2 + 0.9*4 - 1 = 4.6 (truncation, no carry);
    // d1 = 0.5 + 0 - 3 = -2.5 (crash); A0 = d0 + 0.45*A1 = (1 + 2.7 - 2) + 0.45*(-2.5) = 0.575.
    let want = [0.575, -2.5, 4.6, 0.3];
    for (a, w) in adv.iter().zip(want) {
        assert!((a - w).abs() < 1e-12, "{adv:?} vs {want:?}");
    }
}

#[test]
fn without_episode_ends_gae_is_the_discounted_sum_of_td_errors() {
    let (gamma, lambda) = (0.99, 0.95);
    let rewards = [0.3, -0.2, 0.7];
    let values = [1.0, 0.8, 1.1];
    let next_value = [0.8, 1.1, 0.9];
    let mut adv = [0.0; 3];
    gae(&rewards, &values, &next_value, &[true; 3], gamma, lambda, &mut adv);
    let d: Vec<f64> = (0..3).map(|t| rewards[t] + gamma * next_value[t] - values[t]).collect();
    let gl = gamma * lambda;
    let a0 = d[0] + gl * d[1] + gl * gl * d[2];
    assert!((adv[0] - a0).abs() < 1e-12);
}
