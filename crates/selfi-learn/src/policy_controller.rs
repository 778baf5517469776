//! A [`selfi_nav::Controller`] that runs a learned policy (encoder + actor)
//! from a checkpoint: `selfi eval --controller checkpoint:PATH`.
//!
//! Each step it pushes the camera frame into an [`ObservationStack`], stacks
//! it with the goal image, runs the policy in eval mode (batch norm on its
//! running statistics, no autodiff) on the inference device, and executes the
//! **first** action of the predicted sequence (or the single action),
//! clamped to the actor's bounds.

use std::path::Path;

use selfi_core::constants::FOOTPRINT_RADIUS;
use selfi_core::{Action, ActionBounds};
use selfi_nav::{ControlInput, Controller};

use burn::module::Module;
use burn::tensor::Device;

use crate::checkpoint::Checkpoint;
use crate::encoder::images_to_input;
use crate::learn_error::LearnError;
use crate::observation_stack::ObservationStack;
use crate::policy::{Policy, PolicyConfig};

/// A learned policy driving the robot.
#[derive(Debug)]
pub struct PolicyController {
    name: String,
    policy: Policy,
    config: PolicyConfig,
    device: Device,
    stack: ObservationStack,
    robot_radius: f32,
    bounds: ActionBounds,
}

impl PolicyController {
    /// Wraps a policy; it is switched to eval mode (`.valid()`) and moved to
    /// `device` (use a plain, non-autodiff device). The robot-radius input is
    /// `r_r =` [`FOOTPRINT_RADIUS`].
    pub fn new(
        name: impl Into<String>,
        policy: Policy,
        config: PolicyConfig,
        device: &Device,
    ) -> Self {
        let device = device.clone().without_autodiff();
        let policy = policy.valid().to_device(&device);
        Self {
            name: name.into(),
            stack: ObservationStack::new(config.input_size()),
            bounds: config.action_bounds(),
            policy,
            config,
            device,
            robot_radius: FOOTPRINT_RADIUS,
        }
    }

    /// Loads a policy checkpoint (any preset; the architecture comes from its
    /// header). The controller is named `checkpoint:<method>`.
    ///
    /// # Errors
    ///
    /// As [`Policy::from_checkpoint`].
    pub fn from_checkpoint(path: &Path, device: &Device) -> Result<Self, LearnError> {
        let checkpoint = Checkpoint::read(path)?;
        let device = device.clone().without_autodiff();
        let (policy, config) = Policy::from_checkpoint(&checkpoint, &device)?;
        let name = format!("checkpoint:{}", checkpoint.meta().method);
        Ok(Self::new(name, policy, config, &device))
    }

    /// Sets the robot-radius input `r_r` (m).
    pub fn with_robot_radius(mut self, radius: f32) -> Self {
        self.robot_radius = radius;
        self
    }

    /// The policy architecture.
    pub fn config(&self) -> &PolicyConfig {
        &self.config
    }

    /// The full predicted sequence `T x [v, omega]` for this input (also
    /// advances the frame history, like [`Controller::act`]).
    pub fn plan(&mut self, input: &ControlInput) -> Vec<[f32; 2]> {
        self.stack.push(&input.observation.frame);
        let stacked = self
            .stack
            .stacked(&input.goal_image)
            .expect("a frame was just pushed");
        let images = images_to_input(&stacked, 1, self.stack.size(), &self.device)
            .expect("the stack has the policy's size");
        let prev = [input.previous_action.v, input.previous_action.omega];
        self.policy.act_one(images, prev, self.robot_radius)
    }
}

impl Controller for PolicyController {
    fn name(&self) -> &str {
        &self.name
    }

    fn reset(&mut self) {
        self.stack.reset();
    }

    fn act(&mut self, input: &ControlInput) -> Action {
        let plan = self.plan(input);
        let [v, omega] = plan.first().copied().unwrap_or([0.0, 0.0]);
        self.bounds.clamp(Action::new(v, omega))
    }
}
