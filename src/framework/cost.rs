//! The cost function c̄ and the reward shaping of §4.4.

use burn::config::Config;

/// Request and move costs γ_a of §4.4 (the paper's main setting: 0.01 each).
#[derive(Config, Debug, PartialEq)]
pub struct Costs {
    /// γ_Cur: cost of a `Cur` request.
    #[config(default = 0.01)]
    pub cur: f32,
    /// γ_Goal: cost of a `Goal` request.
    #[config(default = 0.01)]
    pub goal: f32,
    /// γ_Sub: cost of a `Sub` request.
    #[config(default = 0.01)]
    pub sub: f32,
    /// c(s, a^do): cost of one `Do` move (constant per move, as in the paper's experiments).
    #[config(default = 0.01)]
    pub do_: f32,
}

impl Costs {
    /// The same cost for all four (the paper's Figure 3 varies them together).
    pub fn uniform(c: f32) -> Self {
        Costs {
            cur: c,
            goal: c,
            sub: c,
            do_: c,
        }
    }

    /// Checks that every cost is finite and non-negative (§4.4 "non-negative real numbers").
    pub fn validate(&self) -> Result<(), super::InvalidValue> {
        for (name, v) in [
            ("cur", self.cur),
            ("goal", self.goal),
            ("sub", self.sub),
            ("do_", self.do_),
        ] {
            if !v.is_finite() || v < 0.0 {
                return Err(super::InvalidValue::new(name, v, "a finite cost ≥ 0").within("costs"));
            }
        }
        Ok(())
    }
}

/// c̃_t = c̄_t + Φ(s_{t+1}, g_{t+1}) − Φ(s_t, g_t), with Φ = 0 once the episode has ended.
#[inline]
pub fn shaped_cost(cost: f32, phi_before: f32, phi_after: f32) -> f32 {
    cost + phi_after - phi_before
}
