//! Parameters of the pedestrian model: ORCA, route following, yielding to the
//! robot, and how imperfectly they see it (reaction time, bounded
//! acceleration, inattention).

use serde::{Deserialize, Serialize};

use crate::sim_error::ConfigError;

/// Parameters of the crowd (SPEC S2.4).
///
/// Pedestrians plan with ORCA (`dodgy_2d`) every `orca_interval_substeps`
/// physics sub-steps and integrate their velocity at every sub-step under hard
/// non-overlap constraints. Toward the robot they behave as the paper's
/// participants were instructed: slow down or stop when it blocks their way,
/// go around it when it does not give way within `patience`, then return to
/// their route.
///
/// They are not perfect avoiders (SPEC S2.4; the paper's robots did touch
/// people): they see the robot as it was `reaction_time` ago, change their
/// walking velocity by at most `max_acceleration`, treat the robot as its body
/// (`robot_clearance` 0), and a seeded `inattentive_share` of them ignores the
/// robot until it is within `notice_distance`. Their own moves never enter the
/// robot's body, so only a moving robot can make contact.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CrowdConfig {
    /// Lower bound of the preferred walking speed drawn when a scenario gives
    /// none (default: `0.8` m/s).
    pub speed_min: f32,
    /// Upper bound of the drawn preferred walking speed (default: `1.4` m/s).
    pub speed_max: f32,
    /// Maximum speed as a multiple of the preferred one, used to catch up after
    /// a detour (default: `1.2`).
    pub max_speed_factor: f32,
    /// Physics sub-steps between two ORCA plans (default: `3`, i.e. ORCA at
    /// 10 Hz with 1/30 s sub-steps; velocities are integrated, and contacts
    /// enforced, every sub-step). Measured on one core for 20 pedestrians in
    /// `env1` (release): about 110 µs of crowd time per control step at 30 Hz,
    /// 45 µs at 10 Hz, 27 µs at 6 Hz.
    pub orca_interval_substeps: u32,
    /// ORCA time horizon toward other agents (default: `2.0` s).
    pub time_horizon: f32,
    /// ORCA time horizon toward static obstacles (default: `0.8` s).
    pub obstacle_time_horizon: f32,
    /// Extra clearance kept from static obstacles beyond the body radius
    /// (default: `0.05` m).
    pub obstacle_margin: f32,
    /// Surface distance within which static obstacles enter a pedestrian's
    /// ORCA problem (default: `1.5` m: at 1.4 m/s a farther surface is more
    /// than `obstacle_time_horizon` away from the 0.3 m margin).
    pub obstacle_range: f32,
    /// Extra ORCA radius each pedestrian keeps toward others (default: `0.05` m).
    pub personal_space: f32,
    /// Extra ORCA radius of the robot as pedestrians see it, beyond its body
    /// radius of 0.3 m (default: `0.0` m: they avoid the body, not the 0.5 m
    /// footprint margin the robot keeps itself).
    pub robot_clearance: f32,
    /// Reaction time toward the robot (default: `0.5` s): pedestrians plan
    /// against the robot's position and velocity of this long ago (rounded to
    /// whole physics sub-steps). `0` gives instant perception.
    pub reaction_time: f32,
    /// Largest change of a pedestrian's walking velocity, speeding up, slowing
    /// down and turning alike (default: `2.0` m/s²; 1.4 m/s to a stop takes
    /// 0.7 s and 0.49 m). Their hard contacts with bodies and walls still stop
    /// them at once.
    pub max_acceleration: f32,
    /// Share of pedestrians, drawn per pedestrian from the seed, who are
    /// inattentive (default: `0.3`): busy with a phone or a conversation, they
    /// leave the robot out of their ORCA problem and yielding until they notice
    /// it. Raising the share with the same seed only adds inattentive people.
    pub inattentive_share: f32,
    /// Surface distance between the bodies (centre distance minus 0.3 m and
    /// 0.25 m) at which an inattentive pedestrian notices the robot, as they
    /// perceive it (default: `1.0` m).
    pub notice_distance: f32,
    /// Surface distance beyond which a pedestrian who noticed the robot forgets
    /// it and becomes inattentive again (default: `2.0` m; at least
    /// `notice_distance`).
    pub forget_distance: f32,
    /// Centre distance within which other agents are ORCA neighbours (default: `4.0` m).
    pub neighbour_distance: f32,
    /// Maximum ORCA neighbours per pedestrian, nearest first (default: `10`).
    pub max_neighbours: usize,
    /// A waypoint is reached within this distance (default: `0.5` m).
    pub waypoint_radius: f32,
    /// Look-ahead along the route segment used to steer back onto the route
    /// after a detour (default: `1.0` m).
    pub lookahead: f32,
    /// The robot blocks a pedestrian when it is ahead of them, closer than this
    /// along their walking direction (default: `2.0` m) ...
    pub yield_distance: f32,
    /// ... and within the sum of the body radii plus this laterally (default: `0.2` m).
    pub yield_lateral_margin: f32,
    /// Speed factor of a pedestrian waiting for the robot to give way (default: `0.3`).
    pub yield_speed_factor: f32,
    /// Gap between the bodies at which a waiting pedestrian stops (default: `0.4` m).
    pub stop_gap: f32,
    /// How long a pedestrian waits for a blocking robot before walking around
    /// it (default: `1.5` s).
    pub patience: f32,
}

impl Default for CrowdConfig {
    fn default() -> Self {
        Self {
            speed_min: 0.8,
            speed_max: 1.4,
            max_speed_factor: 1.2,
            orca_interval_substeps: 3,
            time_horizon: 2.0,
            obstacle_time_horizon: 0.8,
            obstacle_margin: 0.05,
            obstacle_range: 1.5,
            personal_space: 0.05,
            robot_clearance: 0.0,
            reaction_time: 0.5,
            max_acceleration: 2.0,
            inattentive_share: 0.3,
            notice_distance: 1.0,
            forget_distance: 2.0,
            neighbour_distance: 4.0,
            max_neighbours: 10,
            waypoint_radius: 0.5,
            lookahead: 1.0,
            yield_distance: 2.0,
            yield_lateral_margin: 0.2,
            yield_speed_factor: 0.3,
            stop_gap: 0.4,
            patience: 1.5,
        }
    }
}

impl CrowdConfig {
    /// Check every field; the error names the offending one.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let range = |name: &str, v: f32, lo: f32, hi: f32| {
            if v >= lo && v <= hi {
                Ok(())
            } else {
                Err(ConfigError::new(
                    format!("crowd.{name}"),
                    format!("must be in [{lo}, {hi}] (got {v})"),
                ))
            }
        };
        range("speed_min", self.speed_min, 0.1, 3.0)?;
        range("speed_max", self.speed_max, self.speed_min, 3.0)?;
        range("max_speed_factor", self.max_speed_factor, 1.0, 3.0)?;
        if !(1..=30).contains(&self.orca_interval_substeps) {
            return Err(ConfigError::new(
                "crowd.orca_interval_substeps",
                format!("must be in [1, 30] (got {})", self.orca_interval_substeps),
            ));
        }
        range("time_horizon", self.time_horizon, 0.1, 20.0)?;
        range(
            "obstacle_time_horizon",
            self.obstacle_time_horizon,
            0.1,
            20.0,
        )?;
        range("obstacle_margin", self.obstacle_margin, 0.0, 1.0)?;
        range("obstacle_range", self.obstacle_range, 0.5, 20.0)?;
        range("personal_space", self.personal_space, 0.0, 1.0)?;
        range("robot_clearance", self.robot_clearance, 0.0, 2.0)?;
        range("reaction_time", self.reaction_time, 0.0, 3.0)?;
        range("max_acceleration", self.max_acceleration, 0.1, 100.0)?;
        range("inattentive_share", self.inattentive_share, 0.0, 1.0)?;
        range("notice_distance", self.notice_distance, 0.0, 10.0)?;
        range(
            "forget_distance",
            self.forget_distance,
            self.notice_distance,
            20.0,
        )?;
        range("neighbour_distance", self.neighbour_distance, 0.5, 50.0)?;
        if !(1..=100).contains(&self.max_neighbours) {
            return Err(ConfigError::new(
                "crowd.max_neighbours",
                format!("must be in [1, 100] (got {})", self.max_neighbours),
            ));
        }
        range("waypoint_radius", self.waypoint_radius, 0.05, 5.0)?;
        range("lookahead", self.lookahead, 0.1, 10.0)?;
        range("yield_distance", self.yield_distance, 0.0, 20.0)?;
        range("yield_lateral_margin", self.yield_lateral_margin, 0.0, 5.0)?;
        range("yield_speed_factor", self.yield_speed_factor, 0.0, 1.0)?;
        range("stop_gap", self.stop_gap, 0.0, 5.0)?;
        range("patience", self.patience, 0.0, 60.0)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid() {
        CrowdConfig::default().validate().unwrap();
    }

    #[test]
    fn validate_names_the_field() {
        let c = CrowdConfig {
            time_horizon: -1.0,
            ..Default::default()
        };
        assert_eq!(c.validate().unwrap_err().field, "crowd.time_horizon");
        let c = CrowdConfig {
            speed_max: 0.5,
            ..Default::default()
        };
        assert_eq!(c.validate().unwrap_err().field, "crowd.speed_max");
    }

    #[test]
    fn validate_names_the_imperfect_avoidance_fields() {
        let field = |c: CrowdConfig| c.validate().unwrap_err().field;
        let base = CrowdConfig::default;
        assert_eq!(
            field(CrowdConfig {
                reaction_time: -0.1,
                ..base()
            }),
            "crowd.reaction_time"
        );
        assert_eq!(
            field(CrowdConfig {
                max_acceleration: 0.0,
                ..base()
            }),
            "crowd.max_acceleration"
        );
        assert_eq!(
            field(CrowdConfig {
                inattentive_share: 1.5,
                ..base()
            }),
            "crowd.inattentive_share"
        );
        assert_eq!(
            field(CrowdConfig {
                inattentive_share: f32::NAN,
                ..base()
            }),
            "crowd.inattentive_share"
        );
        assert_eq!(
            field(CrowdConfig {
                notice_distance: -1.0,
                ..base()
            }),
            "crowd.notice_distance"
        );
        // Forgetting closer than noticing is refused.
        assert_eq!(
            field(CrowdConfig {
                notice_distance: 1.5,
                forget_distance: 1.0,
                ..base()
            }),
            "crowd.forget_distance"
        );
        CrowdConfig {
            reaction_time: 0.0,
            inattentive_share: 1.0,
            notice_distance: 0.0,
            forget_distance: 0.0,
            ..base()
        }
        .validate()
        .unwrap();
    }

    #[test]
    fn toml_takes_the_new_fields_and_refuses_unknown_ones() {
        let c: CrowdConfig =
            toml::from_str("reaction_time = 0.3\ninattentive_share = 0.5\nnotice_distance = 0.8")
                .unwrap();
        assert_eq!(c.reaction_time, 0.3);
        assert_eq!(c.inattentive_share, 0.5);
        assert_eq!(c.notice_distance, 0.8);
        assert_eq!(c.max_acceleration, CrowdConfig::default().max_acceleration);
        assert!(toml::from_str::<CrowdConfig>("inattentive_fraction = 0.5").is_err());
    }
}
