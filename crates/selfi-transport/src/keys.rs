//! Key expressions of the networked link (SPEC S12), namespaced by fleet so
//! that several fleets can share one Zenoh network:
//!
//! | key expression | publisher | payload |
//! |---|---|---|
//! | `selfi/<fleet>/<robot_id>/transitions` | robot `robot_id` | transitions |
//! | `selfi/<fleet>/<robot_id>/status` | robot `robot_id` | robot status |
//! | `selfi/<fleet>/policy/actor` | the learner | actor weights |
//! | `selfi/<fleet>/learner/status` | the learner | learner status |
//!
//! Liveliness tokens (no payload; each side sees the other come and go):
//! `selfi/<fleet>/learner/alive` (the learner) and
//! `selfi/<fleet>/<robot_id>/alive` (robot `robot_id`).
//!
//! A fleet name is 1 to [`MAX_FLEET_NAME_LEN`] characters among `a-z`,
//! `0-9`, `-` and `_`, starting with a letter or a digit, so it is one
//! key-expression chunk with no Zenoh wildcard or reserved character in it
//! (`*`, `$`, `?`, `#`, `/`). A robot id is the canonical decimal form of a
//! `u32` (`0`, `17`; no sign, no leading zero), so it never collides with
//! the learner's chunks `policy` and `learner`.

use std::fmt;
use std::str::FromStr;

use thiserror::Error;

use crate::excerpt::excerpt;

/// First chunk of every key expression.
pub const PREFIX: &str = "selfi";

/// Longest fleet name, in characters (default: `64`).
pub const MAX_FLEET_NAME_LEN: usize = 64;

/// A name or key expression that is not one of ours.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum KeyError {
    /// An empty fleet name.
    #[error("the fleet name is empty")]
    EmptyFleet,
    /// A fleet name longer than [`MAX_FLEET_NAME_LEN`].
    #[error("the fleet name has {len} characters, at most {MAX_FLEET_NAME_LEN} allowed")]
    FleetTooLong {
        /// Its length in characters.
        len: usize,
    },
    /// A character outside `a-z`, `0-9`, `-`, `_` (or a first character that
    /// is not a letter or digit).
    #[error(
        "the fleet name `{name}` has {character:?} at position {position}: use lowercase letters, \
         digits, `-` and `_`, starting with a letter or digit"
    )]
    FleetCharacter {
        /// The name (capped, see [`crate::excerpt`]).
        name: String,
        /// The offending character.
        character: char,
        /// Its position, counted in characters from 0.
        position: usize,
    },
    /// A robot-id chunk that is not the canonical decimal form of a `u32`.
    #[error("robot id `{segment}` is not a robot id: {reason}")]
    RobotId {
        /// The chunk (capped).
        segment: String,
        /// Why not.
        reason: &'static str,
    },
    /// A key expression that none of ours matches.
    #[error(
        "`{key}` is not a SELFI key expression (selfi/<fleet>/<robot_id>/transitions, \
         selfi/<fleet>/<robot_id>/status, selfi/<fleet>/policy/actor, selfi/<fleet>/learner/status)"
    )]
    UnknownKey {
        /// The key expression (capped).
        key: String,
    },
}

/// A validated fleet name (see the module docs for the rule).
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct FleetName(String);

impl FleetName {
    /// Validates `name`.
    ///
    /// # Errors
    ///
    /// [`KeyError::EmptyFleet`], [`KeyError::FleetTooLong`] or
    /// [`KeyError::FleetCharacter`], naming the first offending character.
    pub fn new(name: impl Into<String>) -> Result<Self, KeyError> {
        let name = name.into();
        let len = name.chars().count();
        if len == 0 {
            return Err(KeyError::EmptyFleet);
        }
        if len > MAX_FLEET_NAME_LEN {
            return Err(KeyError::FleetTooLong { len });
        }
        for (position, character) in name.chars().enumerate() {
            let alnum = character.is_ascii_lowercase() || character.is_ascii_digit();
            let ok = alnum || (position > 0 && matches!(character, '-' | '_'));
            if !ok {
                return Err(KeyError::FleetCharacter {
                    name: excerpt(&name),
                    character,
                    position,
                });
            }
        }
        Ok(Self(name))
    }

    /// The name.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for FleetName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl FromStr for FleetName {
    type Err = KeyError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::new(s)
    }
}

impl AsRef<str> for FleetName {
    fn as_ref(&self) -> &str {
        &self.0
    }
}

/// Parses a robot-id chunk: the canonical decimal form of a `u32`.
///
/// # Errors
///
/// [`KeyError::RobotId`] saying why not.
pub fn parse_robot_id(segment: &str) -> Result<u32, KeyError> {
    let fail = |reason| KeyError::RobotId {
        segment: excerpt(segment),
        reason,
    };
    if segment.is_empty() {
        return Err(fail("it is empty"));
    }
    if !segment.bytes().all(|b| b.is_ascii_digit()) {
        return Err(fail("it must be decimal digits only"));
    }
    if segment.len() > 1 && segment.starts_with('0') {
        return Err(fail("it has a leading zero"));
    }
    segment
        .parse()
        .map_err(|_| fail("it is larger than 4294967295"))
}

/// Transitions of robot `robot_id`: `selfi/<fleet>/<robot_id>/transitions`.
pub fn transitions(fleet: &FleetName, robot_id: u32) -> String {
    Key::Transitions {
        fleet: fleet.clone(),
        robot_id,
    }
    .to_string()
}

/// Status of robot `robot_id`: `selfi/<fleet>/<robot_id>/status`.
pub fn robot_status(fleet: &FleetName, robot_id: u32) -> String {
    Key::RobotStatus {
        fleet: fleet.clone(),
        robot_id,
    }
    .to_string()
}

/// Actor weights of the fleet: `selfi/<fleet>/policy/actor`.
pub fn actor(fleet: &FleetName) -> String {
    Key::Actor {
        fleet: fleet.clone(),
    }
    .to_string()
}

/// Status of the fleet's learner: `selfi/<fleet>/learner/status`.
pub fn learner_status(fleet: &FleetName) -> String {
    Key::LearnerStatus {
        fleet: fleet.clone(),
    }
    .to_string()
}

/// The learner's acknowledgements of robot `robot_id`'s transitions:
/// `selfi/<fleet>/learner/ack/<robot_id>` (under the learner's own keys,
/// so that access control lets only the learner publish it).
pub fn ack(fleet: &FleetName, robot_id: u32) -> String {
    Key::Ack {
        fleet: fleet.clone(),
        robot_id,
    }
    .to_string()
}

/// What the learner subscribes to for transitions: `selfi/<fleet>/*/transitions`.
pub fn all_transitions(fleet: &FleetName) -> String {
    format!("{PREFIX}/{fleet}/*/transitions")
}

/// What the learner (or a monitor) subscribes to for robot status:
/// `selfi/<fleet>/*/status`.
pub fn all_robot_status(fleet: &FleetName) -> String {
    format!("{PREFIX}/{fleet}/*/status")
}

/// Liveliness token of the fleet's learner: `selfi/<fleet>/learner/alive`.
pub fn learner_alive(fleet: &FleetName) -> String {
    format!("{PREFIX}/{fleet}/learner/alive")
}

/// Liveliness token of robot `robot_id`: `selfi/<fleet>/<robot_id>/alive`.
pub fn robot_alive(fleet: &FleetName, robot_id: u32) -> String {
    format!("{PREFIX}/{fleet}/{robot_id}/alive")
}

/// What the learner watches for robots: `selfi/<fleet>/*/alive` (it also
/// matches the learner's own token, which [`alive_robot_id`] tells apart).
pub fn all_alive(fleet: &FleetName) -> String {
    format!("{PREFIX}/{fleet}/*/alive")
}

/// The robot whose liveliness token `key` is (`None`: not a robot's token
/// of `fleet`, e.g. the learner's).
pub fn alive_robot_id(fleet: &FleetName, key: &str) -> Option<u32> {
    let rest = key
        .strip_prefix(PREFIX)?
        .strip_prefix('/')?
        .strip_prefix(fleet.as_str())?
        .strip_prefix('/')?;
    parse_robot_id(rest.strip_suffix("/alive")?).ok()
}

/// One concrete key expression, parsed.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Key {
    /// `selfi/<fleet>/<robot_id>/transitions`.
    Transitions {
        /// The fleet.
        fleet: FleetName,
        /// The publishing robot.
        robot_id: u32,
    },
    /// `selfi/<fleet>/<robot_id>/status`.
    RobotStatus {
        /// The fleet.
        fleet: FleetName,
        /// The publishing robot.
        robot_id: u32,
    },
    /// `selfi/<fleet>/policy/actor`.
    Actor {
        /// The fleet.
        fleet: FleetName,
    },
    /// `selfi/<fleet>/learner/status`.
    LearnerStatus {
        /// The fleet.
        fleet: FleetName,
    },
    /// `selfi/<fleet>/learner/ack/<robot_id>`.
    Ack {
        /// The fleet.
        fleet: FleetName,
        /// The robot addressed (the learner publishes it).
        robot_id: u32,
    },
}

impl Key {
    /// Parses a concrete key expression (no wildcards), e.g. the key of a
    /// received sample, so a link can check that a message's robot id is
    /// the one its key names.
    ///
    /// # Errors
    ///
    /// [`KeyError::UnknownKey`] if it has not the layout of one of ours; the
    /// fleet or robot-id error if a chunk is invalid.
    pub fn parse(key: &str) -> Result<Self, KeyError> {
        let unknown = || KeyError::UnknownKey { key: excerpt(key) };
        let chunks: Vec<&str> = key.split('/').collect();
        if let [prefix, fleet, "learner", "ack", robot] = chunks.as_slice()
            && *prefix == PREFIX
        {
            return Ok(Key::Ack {
                fleet: FleetName::new(*fleet)?,
                robot_id: parse_robot_id(robot)?,
            });
        }
        let [prefix, fleet, who, what] = chunks.as_slice() else {
            return Err(unknown());
        };
        if *prefix != PREFIX {
            return Err(unknown());
        }
        let fleet = FleetName::new(*fleet)?;
        match (*who, *what) {
            ("policy", "actor") => Ok(Key::Actor { fleet }),
            ("learner", "status") => Ok(Key::LearnerStatus { fleet }),
            (robot, "transitions") => Ok(Key::Transitions {
                fleet,
                robot_id: parse_robot_id(robot)?,
            }),
            (robot, "status") => Ok(Key::RobotStatus {
                fleet,
                robot_id: parse_robot_id(robot)?,
            }),
            _ => Err(unknown()),
        }
    }

    /// The fleet the key belongs to.
    pub fn fleet(&self) -> &FleetName {
        match self {
            Key::Transitions { fleet, .. }
            | Key::RobotStatus { fleet, .. }
            | Key::Actor { fleet }
            | Key::LearnerStatus { fleet }
            | Key::Ack { fleet, .. } => fleet,
        }
    }

    /// The robot that publishes on it (`None` for the learner's keys).
    pub fn robot_id(&self) -> Option<u32> {
        match self {
            Key::Transitions { robot_id, .. } | Key::RobotStatus { robot_id, .. } => {
                Some(*robot_id)
            }
            Key::Actor { .. } | Key::LearnerStatus { .. } | Key::Ack { .. } => None,
        }
    }

    /// The robot a message on it names in its metadata `robot_id`: the
    /// publisher of a robot's key, the robot addressed by an ack.
    pub fn named_robot(&self) -> Option<u32> {
        match self {
            Key::Ack { robot_id, .. } => Some(*robot_id),
            other => other.robot_id(),
        }
    }
}

impl fmt::Display for Key {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Key::Transitions { fleet, robot_id } => {
                write!(f, "{PREFIX}/{fleet}/{robot_id}/transitions")
            }
            Key::RobotStatus { fleet, robot_id } => write!(f, "{PREFIX}/{fleet}/{robot_id}/status"),
            Key::Actor { fleet } => write!(f, "{PREFIX}/{fleet}/policy/actor"),
            Key::LearnerStatus { fleet } => write!(f, "{PREFIX}/{fleet}/learner/status"),
            Key::Ack { fleet, robot_id } => write!(f, "{PREFIX}/{fleet}/learner/ack/{robot_id}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;

    fn lab() -> FleetName {
        FleetName::new("lab-1").unwrap()
    }

    #[test]
    fn keys_are_namespaced_by_fleet() {
        let f = lab();
        assert_eq!(transitions(&f, 3), "selfi/lab-1/3/transitions");
        assert_eq!(robot_status(&f, 3), "selfi/lab-1/3/status");
        assert_eq!(actor(&f), "selfi/lab-1/policy/actor");
        assert_eq!(learner_status(&f), "selfi/lab-1/learner/status");
        assert_eq!(all_transitions(&f), "selfi/lab-1/*/transitions");
        assert_eq!(all_robot_status(&f), "selfi/lab-1/*/status");
        assert_eq!(learner_alive(&f), "selfi/lab-1/learner/alive");
        assert_eq!(robot_alive(&f, 3), "selfi/lab-1/3/alive");
        assert_eq!(all_alive(&f), "selfi/lab-1/*/alive");
        assert_eq!(ack(&f, 3), "selfi/lab-1/learner/ack/3");
    }

    #[test]
    fn liveliness_tokens_name_their_robot_and_not_the_learner() {
        let f = lab();
        assert_eq!(alive_robot_id(&f, &robot_alive(&f, 42)), Some(42));
        assert_eq!(alive_robot_id(&f, &learner_alive(&f)), None);
        let other = FleetName::new("lab-2").unwrap();
        assert_eq!(alive_robot_id(&f, &robot_alive(&other, 1)), None);
        assert_eq!(alive_robot_id(&f, "selfi/lab-1/07/alive"), None);
        assert_eq!(alive_robot_id(&f, "selfi/lab-1/7/status"), None);
    }

    #[test]
    fn every_key_parses_back() {
        let f = lab();
        for key in [
            Key::Transitions {
                fleet: f.clone(),
                robot_id: 0,
            },
            Key::RobotStatus {
                fleet: f.clone(),
                robot_id: u32::MAX,
            },
            Key::Actor { fleet: f.clone() },
            Key::LearnerStatus { fleet: f.clone() },
            Key::Ack {
                fleet: f.clone(),
                robot_id: 7,
            },
        ] {
            assert_eq!(Key::parse(&key.to_string()).unwrap(), key);
        }
        assert!(Key::parse("selfi/lab-1/learner/ack/07").is_err());
        assert!(Key::parse("selfi/lab-1/learner/ack").is_err());
        let ack_key = Key::parse(&ack(&f, 7)).unwrap();
        assert_eq!((ack_key.robot_id(), ack_key.named_robot()), (None, Some(7)));
    }

    #[test]
    fn fleet_names_follow_the_rule() {
        for ok in ["a", "0", "lab-1", "lab_2", &"x".repeat(MAX_FLEET_NAME_LEN)] {
            assert_eq!(FleetName::new(ok).unwrap().as_str(), ok);
        }
        assert_eq!(FleetName::new(""), Err(KeyError::EmptyFleet));
        assert_eq!(
            FleetName::new("x".repeat(MAX_FLEET_NAME_LEN + 1)),
            Err(KeyError::FleetTooLong {
                len: MAX_FLEET_NAME_LEN + 1
            })
        );
        for (bad, character, position) in [
            ("Lab", 'L', 0),
            ("-lab", '-', 0),
            ("_lab", '_', 0),
            ("lab/1", '/', 3),
            ("lab*", '*', 3),
            ("lab$", '$', 3),
            ("lab?", '?', 3),
            ("lab#", '#', 3),
            ("lab 1", ' ', 3),
            ("läb", 'ä', 1),
        ] {
            match FleetName::new(bad) {
                Err(KeyError::FleetCharacter {
                    character: c,
                    position: p,
                    ..
                }) => assert_eq!((c, p), (character, position), "{bad}"),
                other => panic!("{bad}: {other:?}"),
            }
        }
    }

    #[test]
    fn fleet_error_names_the_character() {
        let message = FleetName::new("lab/1").unwrap_err().to_string();
        assert!(message.contains("'/' at position 3"), "{message}");
    }

    #[test]
    fn robot_ids_are_canonical_decimal_u32() {
        assert_eq!(parse_robot_id("0"), Ok(0));
        assert_eq!(parse_robot_id("17"), Ok(17));
        assert_eq!(parse_robot_id("4294967295"), Ok(u32::MAX));
        for bad in [
            "",
            "01",
            "+1",
            "-1",
            "1.0",
            "x",
            "4294967296",
            "99999999999999999999",
        ] {
            assert!(
                matches!(parse_robot_id(bad), Err(KeyError::RobotId { .. })),
                "{bad}"
            );
        }
    }

    #[test]
    fn foreign_keys_are_refused() {
        for bad in [
            "",
            "selfi",
            "selfi/lab-1/policy",
            "other/lab-1/policy/actor",
            "selfi/lab-1/policy/actor/extra",
            "selfi/lab-1/learner/actor",
            "selfi/lab-1/3/weights",
            "selfi/lab-1/*/transitions",
            "selfi/Lab/3/status",
            "selfi/lab-1/03/status",
        ] {
            assert!(Key::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_key_names_its_fleet_and_robot() {
        let key = Key::parse("selfi/lab-1/7/transitions").unwrap();
        assert_eq!(key.fleet(), &lab());
        assert_eq!(key.robot_id(), Some(7));
        assert_eq!(
            Key::parse("selfi/lab-1/policy/actor").unwrap().robot_id(),
            None
        );
    }

    proptest! {
        #[test]
        fn valid_names_round_trip_through_keys(
            fleet in "[a-z0-9][a-z0-9_-]{0,63}",
            robot_id in any::<u32>(),
        ) {
            let fleet = FleetName::new(fleet).unwrap();
            let key = transitions(&fleet, robot_id);
            let parsed = Key::parse(&key).unwrap();
            prop_assert_eq!(parsed.fleet(), &fleet);
            prop_assert_eq!(parsed.robot_id(), Some(robot_id));
        }

        #[test]
        fn any_string_parses_or_errs_without_panicking(key in "\\PC{0,80}") {
            let _ = Key::parse(&key);
            let _ = FleetName::new(key);
        }
    }
}
