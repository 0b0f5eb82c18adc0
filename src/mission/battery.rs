//! Low battery in flight: a drone's reported voltage, low-pass filtered
//! (it sags under load and is noisy), must stay below a threshold for a
//! while before the swarm lands, so a burst of thrust does not end a mission
//! but a drained battery does. Pure: the times come in with the samples.

/// When to land on a low battery.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatteryPolicy {
    /// Land when the filtered voltage stays below this (V).
    pub land_below_v: f64,
    /// … for this long (s).
    pub for_s: f64,
    /// Time constant of the first-order low-pass filter (s).
    pub filter_s: f64,
}

/// One drone's filtered battery voltage and how long it has been low.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BatteryWatch {
    filtered_v: Option<f64>,
    last_t_s: Option<f64>,
    low_since_s: Option<f64>,
}

impl BatteryWatch {
    /// Feed a reading (None: the drone reports none) at `t_s`. Returns the
    /// filtered voltage and how long it has been low once it has been
    /// below the threshold for `policy.for_s`.
    pub fn update(
        &mut self,
        reading_v: Option<f64>,
        t_s: f64,
        policy: &BatteryPolicy,
    ) -> Option<(f64, f64)> {
        let v = reading_v.filter(|v| v.is_finite() && *v > 0.0)?;
        let filtered = match (self.filtered_v, self.last_t_s) {
            (Some(f), Some(t0)) if t_s > t0 => {
                let alpha = 1.0 - (-(t_s - t0) / policy.filter_s.max(1e-6)).exp();
                f + alpha * (v - f)
            }
            (Some(f), _) => f,
            _ => v,
        };
        self.filtered_v = Some(filtered);
        self.last_t_s = Some(t_s);
        if filtered >= policy.land_below_v {
            self.low_since_s = None;
            return None;
        }
        let since = *self.low_since_s.get_or_insert(t_s);
        (t_s - since >= policy.for_s).then_some((filtered, t_s - since))
    }

    pub fn filtered_v(&self) -> Option<f64> {
        self.filtered_v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const POLICY: BatteryPolicy = BatteryPolicy {
        land_below_v: 3.4,
        for_s: 2.0,
        filter_s: 0.5,
    };

    #[test]
    fn a_short_sag_does_not_land_a_drained_battery_does() {
        let mut w = BatteryWatch::default();
        let dt = 0.02;
        // 3.8 V, then a 0.5 s sag to 3.2 V under a burst of thrust.
        for k in 0..300 {
            let t = k as f64 * dt;
            let v = if (2.0..2.5).contains(&t) { 3.2 } else { 3.8 };
            assert_eq!(w.update(Some(v), t, &POLICY), None, "t = {t}");
        }
        // Drained: 3.3 V from t = 6 s on lands about 2 s (+ the filter's lag) later.
        let mut landed_at = None;
        for k in 300..700 {
            let t = k as f64 * dt;
            if let Some((v, for_s)) = w.update(Some(3.3), t, &POLICY) {
                assert!(v < 3.4 && for_s >= 2.0);
                landed_at = Some(t);
                break;
            }
        }
        let t = landed_at.expect("a drained battery must land");
        assert!((8.0..9.0).contains(&t), "{t}");
        // No reading, or nonsense: nothing happens.
        let mut w = BatteryWatch::default();
        assert_eq!(w.update(None, 0.0, &POLICY), None);
        assert_eq!(w.update(Some(f64::NAN), 1.0, &POLICY), None);
        assert_eq!(w.filtered_v(), None);
    }
}
