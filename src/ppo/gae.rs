//! Generalised advantage estimation (eq. 22) with crash = terminal and time limit = truncation.
//!
//! For each step t the caller supplies `next_value[t]`, the value to bootstrap from:
//! V(s_{t+1}) while the episode runs, V(final_obs) when the step hit the time limit (a
//! truncation: the episode was cut, not ended, so its tail is estimated), and 0 after a crash
//! (terminal: nothing follows). `cont[t]` is false when an episode ended at step t (crash or time
//! limit), which stops the lambda-sum from running into the next episode.

/// Advantages of one environment's consecutive steps; `adv` and the inputs have equal length.
pub fn gae(
    rewards: &[f64],
    values: &[f64],
    next_value: &[f64],
    cont: &[bool],
    gamma: f64,
    lambda: f64,
    adv: &mut [f64],
) {
    let n = rewards.len();
    assert!(values.len() == n && next_value.len() == n && cont.len() == n && adv.len() == n);
    let mut last = 0.0;
    for t in (0..n).rev() {
        let delta = rewards[t] + gamma * next_value[t] - values[t];
        let carry = if cont[t] { gamma * lambda * last } else { 0.0 };
        last = delta + carry;
        adv[t] = last;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn single_step_advantage_is_the_td_error() {
        let mut a = [0.0];
        gae(&[1.0], &[0.5], &[2.0], &[true], 0.9, 0.8, &mut a);
        assert!((a[0] - (1.0 + 0.9 * 2.0 - 0.5)).abs() < 1e-15);
    }
}
