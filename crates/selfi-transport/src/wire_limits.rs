//! Size limits a receiver enforces on a buffer *before* parsing any of it:
//! the buffer's length and the header length declared in its first 8 bytes.

use selfi_core::constants::{HORIZON, TRACK_LENGTH};
use selfi_learn::runtime::MessageLimits;

use crate::wire_error::WireError;

/// Length of the little-endian `u64` header-length prefix of safetensors.
pub const HEADER_PREFIX_BYTES: usize = 8;

/// What a receiver accepts before deserialising.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WireLimits {
    /// Largest message, prefix, header and tensor data together (default:
    /// `64 MiB`; [`WireLimits::for_robot_messages`] gives a tight bound for a
    /// learner).
    pub max_message_bytes: usize,
    /// Largest JSON header (default: `16 KiB`; a transition's header is
    /// about 1 KiB).
    pub max_header_bytes: usize,
}

impl Default for WireLimits {
    fn default() -> Self {
        Self {
            max_message_bytes: 64 << 20,
            max_header_bytes: 16 << 10,
        }
    }
}

impl WireLimits {
    /// The tightest limits for robot → learner messages that still admit
    /// every message `limits` accepts: a transition with `feature_dim`
    /// features, `max_points` cloud points and `max_pedestrians` tracks,
    /// plus the default header bound. Saturates at `usize::MAX` rather than
    /// overflow for huge `limits`.
    pub fn for_robot_messages(limits: &MessageLimits) -> Self {
        let header = Self::default().max_header_bytes;
        let fixed_floats = 2                     // prev_action
            + 2 * HORIZON                        // plan
            + 1                                  // reward
            + 3                                  // goal_pose
            + 3 * TRACK_LENGTH                   // robot_past
            + 2; // objective_prev_action
        let floats = [
            limits.feature_dim.saturating_mul(2), // features, next_features
            limits.max_points.saturating_mul(2),  // cloud
            limits.max_pedestrians.saturating_mul(2 * TRACK_LENGTH), // ped_tracks
        ]
        .into_iter()
        .fold(fixed_floats, usize::saturating_add);
        let data = floats
            .saturating_mul(4)
            .saturating_add(4 /* flags */ + 2 * 8 /* episode, step */);
        Self {
            max_message_bytes: data.saturating_add(HEADER_PREFIX_BYTES + header),
            max_header_bytes: header,
        }
    }

    /// Limits for learner → robot messages that admit weights of up to
    /// `limits.max_weights_bytes` (saturating at `usize::MAX`).
    pub fn for_learner_messages(limits: &MessageLimits) -> Self {
        let header = Self::default().max_header_bytes;
        Self {
            max_message_bytes: limits
                .max_weights_bytes
                .saturating_add(8 /* learner_step */ + HEADER_PREFIX_BYTES + header),
            max_header_bytes: header,
        }
    }

    /// Checks the length of `bytes` and of the header it declares, reading
    /// nothing past the 8-byte prefix.
    ///
    /// # Errors
    ///
    /// [`WireError::TooLarge`], [`WireError::Truncated`] or
    /// [`WireError::HeaderTooLarge`].
    pub fn check_frame(&self, bytes: &[u8]) -> Result<(), WireError> {
        if bytes.len() > self.max_message_bytes {
            return Err(WireError::TooLarge {
                bytes: bytes.len(),
                max: self.max_message_bytes,
            });
        }
        let Some(prefix) = bytes.first_chunk::<HEADER_PREFIX_BYTES>() else {
            return Err(WireError::Truncated {
                bytes: bytes.len(),
                reason: format!("shorter than the {HEADER_PREFIX_BYTES}-byte header length"),
            });
        };
        let declared = u64::from_le_bytes(*prefix);
        if declared > self.max_header_bytes as u64 {
            return Err(WireError::HeaderTooLarge {
                declared,
                max: self.max_header_bytes,
            });
        }
        // `declared <= max_header_bytes`, so it fits a usize and the sum does not overflow.
        let end = HEADER_PREFIX_BYTES + declared as usize;
        if end > bytes.len() {
            return Err(WireError::Truncated {
                bytes: bytes.len(),
                reason: format!("the {declared}-byte header it declares ends at byte {end}"),
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use selfi_core::ActionBounds;

    use super::*;

    fn frame(declared: u64, total: usize) -> Vec<u8> {
        let mut b = declared.to_le_bytes().to_vec();
        b.resize(total, b' ');
        b
    }

    #[test]
    fn a_buffer_over_the_limit_is_refused_by_its_length_alone() {
        let limits = WireLimits {
            max_message_bytes: 100,
            max_header_bytes: 50,
        };
        assert_eq!(
            limits.check_frame(&frame(10, 101)),
            Err(WireError::TooLarge {
                bytes: 101,
                max: 100
            })
        );
        assert_eq!(limits.check_frame(&frame(10, 100)), Ok(()));
    }

    #[test]
    fn a_huge_declared_header_is_refused_before_parsing() {
        let limits = WireLimits::default();
        for declared in [u64::MAX, u64::MAX - 7, 1 << 40, 16 << 10 | 1] {
            assert!(matches!(
                limits.check_frame(&frame(declared, 64)),
                Err(WireError::HeaderTooLarge { .. })
            ));
        }
    }

    #[test]
    fn short_buffers_are_truncated() {
        let limits = WireLimits::default();
        for b in [vec![], vec![0; 7], frame(100, 107)] {
            assert!(matches!(
                limits.check_frame(&b),
                Err(WireError::Truncated { .. })
            ));
        }
        assert_eq!(limits.check_frame(&frame(100, 108)), Ok(()));
    }

    #[test]
    fn robot_limits_grow_with_the_message_limits() {
        let small = MessageLimits::new(64, ActionBounds::default());
        let large = MessageLimits::new(512, ActionBounds::default());
        let (s, l) = (
            WireLimits::for_robot_messages(&small),
            WireLimits::for_robot_messages(&large),
        );
        assert_eq!(
            l.max_message_bytes - s.max_message_bytes,
            2 * 4 * (512 - 64)
        );
        assert!(l.max_message_bytes < 1 << 20);
    }

    #[test]
    fn unbounded_message_limits_saturate_instead_of_overflowing() {
        let mut huge = MessageLimits::new(usize::MAX, ActionBounds::default());
        huge.max_points = usize::MAX;
        huge.max_weights_bytes = usize::MAX;
        assert_eq!(
            WireLimits::for_robot_messages(&huge).max_message_bytes,
            usize::MAX
        );
        assert_eq!(
            WireLimits::for_learner_messages(&huge).max_message_bytes,
            usize::MAX
        );
    }
}
