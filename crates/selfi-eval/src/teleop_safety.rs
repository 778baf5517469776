//! The scripted teleoperator's guard against contact (SPEC S2.7: it never
//! makes contact itself).
//!
//! A command given now is applied during the *next* control step (the
//! robot's command delay), and the body velocity lags behind the applied
//! command. So [`StoppingCheck`] allows a command only if the robot, given
//! that command and then only stop commands, comes to rest without its body
//! (radius [`ROBOT_BODY_RADIUS`] plus `margin`, plus 0.15 m more for
//! pedestrians) getting any closer to a static object or a pedestrian once
//! inside that distance. The prediction
//! runs a copy of the simulator's own [`RobotDynamics`] (delay, dead zone,
//! lag, unicycle) at the physics sub-step; pedestrians are extrapolated at
//! their current velocity. By induction over the teleoperated steps (the
//! first one starts at rest: the takeover stops the robot), a teleoperator
//! that only sends allowed commands, or stop, never touches anything static,
//! and never drives into a pedestrian it can see.

use nalgebra::{Point2, Vector2};
use selfi_core::constants::{PEDESTRIAN_RADIUS, PHYSICS_SUBSTEPS, ROBOT_BODY_RADIUS};
use selfi_core::{Action, ContactKind, PedestrianState};
use selfi_sim::robot_dynamics::RobotDynamics;
use selfi_sim::simulator::SUBSTEP_DT;

use crate::StaticMap;

/// Decides whether a teleoperator command is safe to send.
pub trait CommandGuard {
    /// Whether `command`, sent now, keeps the robot out of contact.
    fn allows(&self, command: Action) -> bool;
}

/// Allows every command (e.g. for a teleoperator without a world model).
#[derive(Debug, Default, Clone, Copy)]
pub struct AllowAll;

impl CommandGuard for AllowAll {
    fn allows(&self, _command: Action) -> bool {
        true
    }
}

/// Control steps of stop commands after the checked one, beyond the
/// command delay, for the lagged velocity to die out (0.25 s time constant:
/// 2 steps leave 7 % of the speed, under 1 cm at 0.5 m/s).
const SETTLE_STEPS: usize = 2;

/// Extra margin (m) kept from pedestrians on top of `margin`: they are
/// extrapolated at constant velocity but react, turn and slow down.
const PEDESTRIAN_EXTRA_MARGIN: f32 = 0.15;

/// The stop-in-time check (see the module documentation).
#[derive(Debug, Clone, Copy)]
pub struct StoppingCheck<'a, M: StaticMap + ?Sized> {
    /// The robot now: pose, lagged velocity and queued commands.
    pub robot: &'a RobotDynamics,
    /// Static geometry as placed in the episode.
    pub map: &'a M,
    /// Pedestrians now (ground truth).
    pub pedestrians: &'a [PedestrianState],
    /// Margin on the robot's body radius (m) (the teleoperator's default: `0.03` m).
    pub margin: f32,
}

impl<M: StaticMap + ?Sized> StoppingCheck<'_, M> {
    /// Distance (m) from `p` to the nearest pedestrian surface at `t` s ahead
    /// (robot-centre to pedestrian-centre minus the pedestrian radius).
    fn pedestrian_distance(&self, p: Point2<f32>, t: f32) -> f32 {
        self.pedestrians
            .iter()
            .map(|q| {
                let c: Vector2<f32> = q.position + q.velocity * t;
                (p.coords - c).norm() - PEDESTRIAN_RADIUS
            })
            .fold(f32::INFINITY, f32::min)
    }
}

impl<M: StaticMap + ?Sized> CommandGuard for StoppingCheck<'_, M> {
    fn allows(&self, command: Action) -> bool {
        let limit = ROBOT_BODY_RADIUS + self.margin;
        let pedestrian_limit = limit + PEDESTRIAN_EXTRA_MARGIN;
        let mut robot = self.robot.clone();
        let steps = 1 + robot.config().command_delay_steps + SETTLE_STEPS;
        let mut t = 0.0f32;
        for step in 0..steps {
            robot.begin_step(if step == 0 { command } else { Action::STOP });
            for _ in 0..PHYSICS_SUBSTEPS {
                let here = robot.position();
                let (static_here, ped_here) = (
                    self.map.distance_to_static(here),
                    self.pedestrian_distance(here, t),
                );
                t += SUBSTEP_DT;
                let mut unsafe_move = false;
                robot.substep(SUBSTEP_DT, |p| {
                    let s = self.map.distance_to_static(*p);
                    let q = self.pedestrian_distance(*p, t);
                    if (s < limit && s < static_here) || (q < pedestrian_limit && q < ped_here) {
                        unsafe_move = true;
                        Some(ContactKind::Static)
                    } else {
                        None
                    }
                });
                if unsafe_move {
                    return false;
                }
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ObjectKind, PrimitiveMap};
    use selfi_core::pose_from_xyt;
    use selfi_sim::robot_dynamics::RobotDynamicsConfig;

    /// A wall at x = 1, the robot at the origin facing it.
    fn scene(x: f32) -> (PrimitiveMap, RobotDynamics) {
        let map = PrimitiveMap::new(Point2::new(-5.0, -5.0), Point2::new(5.0, 5.0))
            .with_wall(Point2::new(1.0, -5.0), Point2::new(1.0, 5.0));
        let robot = RobotDynamics::new(RobotDynamicsConfig::default(), pose_from_xyt(x, 0.0, 0.0));
        (map, robot)
    }

    #[test]
    fn driving_at_a_wall_is_refused_only_when_it_cannot_stop_in_time() {
        let (map, robot) = scene(-1.0);
        let check = StoppingCheck {
            robot: &robot,
            map: &map,
            pedestrians: &[],
            margin: 0.03,
        };
        // 2 m from the wall: 1.67 m of room to the body plus margin.
        assert!(check.allows(Action::new(0.5, 0.0)));
        // 0.1 m of room to the margin: a 0.5 m/s command, applied a step
        // from now through the velocity lag, needs about 0.17 m to stop.
        let (map, robot) = scene(0.57);
        let check = StoppingCheck {
            robot: &robot,
            map: &map,
            pedestrians: &[],
            margin: 0.03,
        };
        assert!(!check.allows(Action::new(0.5, 0.0)));
        assert!(check.allows(Action::new(0.1, 0.0)));
        // Turning in place and stopping are always allowed from rest.
        assert!(check.allows(Action::new(0.0, 1.0)));
        assert!(check.allows(Action::STOP));
        // Driving away is allowed even inside the margin.
        let (map, robot) = scene(0.69);
        let mut away = robot.clone();
        away.place(pose_from_xyt(0.69, 0.0, std::f32::consts::PI));
        let check = StoppingCheck {
            robot: &away,
            map: &map,
            pedestrians: &[],
            margin: 0.03,
        };
        assert!(check.allows(Action::new(0.3, 0.0)));
        let _ = robot;
    }

    #[test]
    fn a_pedestrian_ahead_blocks_driving_into_it() {
        let map = PrimitiveMap::new(Point2::new(-5.0, -5.0), Point2::new(5.0, 5.0)).with_circle(
            Point2::new(4.0, 4.0),
            0.1,
            ObjectKind::SmallObject,
        );
        let robot =
            RobotDynamics::new(RobotDynamicsConfig::default(), pose_from_xyt(0.0, 0.0, 0.0));
        let peds = [PedestrianState {
            id: 1,
            position: Vector2::new(0.65, 0.0),
            velocity: Vector2::zeros(),
        }];
        let check = StoppingCheck {
            robot: &robot,
            map: &map,
            pedestrians: &peds,
            margin: 0.03,
        };
        assert!(!check.allows(Action::new(0.5, 0.0)));
        assert!(check.allows(Action::new(0.0, 0.5)));
    }
}
