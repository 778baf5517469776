//! Zenoh access control (ACL) for a fleet: which certificate may publish,
//! subscribe to and declare what, matched by the subject common name of
//! the peer's TLS certificate.
//!
//! Everything not allowed is denied (`default_permission: "deny"`), so a
//! peer whose certificate names nobody in the fleet can say and hear
//! nothing. For robot `R` (common name `CN_R`) the rules allow, in each
//! direction, exactly what the links send (`*` stands for the fleet chunk,
//! which the fleet's CA and the links' subscriptions already fix):
//!
//! | from → to | `put` | `liveliness_token` | `declare_subscriber` | `declare_liveliness_subscriber`, `liveliness_query` |
//! |---|---|---|---|---|
//! | robot `R` → learner | `selfi/*/R/transitions`, `selfi/*/R/status` | `selfi/*/R/alive` | `selfi/*/policy/actor`, `selfi/*/learner/status`, `selfi/*/learner/ack/R` | `selfi/*/learner/alive` |
//! | learner → robot `R` | `selfi/*/policy/actor`, `selfi/*/learner/status`, `selfi/*/learner/ack/R` | `selfi/*/learner/alive` | `selfi/*/*/transitions`, `selfi/*/*/status` | `selfi/*/*/alive` |
//!
//! The learner installs both rows for every robot of the fleet (first row
//! on ingress, second on egress), so a robot can publish only under its
//! own id and only the learner's session can publish weights, learner
//! status and acknowledgements. Robot `R` installs them for the learner's
//! common name (first row on egress, second on ingress), so it takes
//! weights from the learner's certificate alone.

use std::collections::BTreeMap;

/// Which end of the link installs the rules.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AccessSide {
    /// The learner: its peers are the fleet's robots.
    Learner,
    /// Robot `id`: its peer is the learner.
    Robot(u32),
}

/// The fleet's certificate common names, and which end installs the rules.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AccessControl {
    /// Which end installs the rules.
    pub side: AccessSide,
    /// The common name of the learner's certificate.
    pub learner_common_name: String,
    /// The common name of each robot's certificate, by robot id.
    pub robots: BTreeMap<u32, String>,
}

/// `text` as a JSON string literal.
pub(crate) fn json_string(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 2);
    out.push('"');
    for c in text.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if c.is_control() => out.push_str(&format!("\\u{:04x}", u32::from(c))),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

fn json_list(items: &[String]) -> String {
    let quoted: Vec<String> = items.iter().map(|s| json_string(s)).collect();
    format!("[{}]", quoted.join(", "))
}

/// The direction of one row of the table in the module docs.
#[derive(Clone, Copy)]
enum Direction {
    RobotToLearner,
    LearnerToRobot,
}

/// `(messages, key expressions)` of one row, for robot `id`.
fn row(direction: Direction, id: u32) -> [(&'static [&'static str], Vec<String>); 4] {
    let k = |rest: &str| format!("selfi/*/{rest}");
    let learner_keys = vec![
        k("policy/actor"),
        k("learner/status"),
        k(&format!("learner/ack/{id}")),
    ];
    const LIVELINESS_WATCH: &[&str] = &["declare_liveliness_subscriber", "liveliness_query"];
    match direction {
        Direction::RobotToLearner => [
            (
                &["put"],
                vec![k(&format!("{id}/transitions")), k(&format!("{id}/status"))],
            ),
            (&["liveliness_token"], vec![k(&format!("{id}/alive"))]),
            (&["declare_subscriber"], learner_keys),
            (LIVELINESS_WATCH, vec![k("learner/alive")]),
        ],
        Direction::LearnerToRobot => [
            (&["put"], learner_keys),
            (&["liveliness_token"], vec![k("learner/alive")]),
            (
                &["declare_subscriber"],
                vec![k("*/transitions"), k("*/status")],
            ),
            (LIVELINESS_WATCH, vec![k("*/alive")]),
        ],
    }
}

impl AccessControl {
    /// The rules as the JSON5 value of zenoh's `access_control` key.
    pub fn to_json5(&self) -> String {
        // (subject id, common name, robot id) of every peer this end admits.
        let peers: Vec<(String, &str, u32)> = match self.side {
            AccessSide::Learner => self
                .robots
                .iter()
                .map(|(id, cn)| (format!("robot-{id}"), cn.as_str(), *id))
                .collect(),
            AccessSide::Robot(id) => {
                vec![("learner".into(), self.learner_common_name.as_str(), id)]
            }
        };
        let (ingress, egress) = match self.side {
            AccessSide::Learner => (Direction::RobotToLearner, Direction::LearnerToRobot),
            AccessSide::Robot(_) => (Direction::LearnerToRobot, Direction::RobotToLearner),
        };
        let mut rules = Vec::new();
        let mut subjects = Vec::new();
        let mut policies = Vec::new();
        for (subject, common_name, id) in &peers {
            let mut rule_ids = Vec::new();
            for (flow, direction) in [("ingress", ingress), ("egress", egress)] {
                for (n, (messages, keys)) in row(direction, *id).into_iter().enumerate() {
                    let rule_id = format!("{subject}-{flow}-{n}");
                    let messages: Vec<String> = messages.iter().map(|m| m.to_string()).collect();
                    rules.push(format!(
                        "{{id: {}, messages: {}, flows: [\"{flow}\"], permission: \"allow\", key_exprs: {}}}",
                        json_string(&rule_id),
                        json_list(&messages),
                        json_list(&keys)
                    ));
                    rule_ids.push(rule_id);
                }
            }
            subjects.push(format!(
                "{{id: {}, cert_common_names: [{}], link_protocols: [\"tls\"]}}",
                json_string(subject),
                json_string(common_name)
            ));
            policies.push(format!(
                "{{id: {}, rules: {}, subjects: [{}]}}",
                json_string(&format!("{subject}-policy")),
                json_list(&rule_ids),
                json_string(subject)
            ));
        }
        format!(
            "{{enabled: true, default_permission: \"deny\", rules: [{}], subjects: [{}], policies: [{}]}}",
            rules.join(", "),
            subjects.join(", "),
            policies.join(", ")
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fleet(side: AccessSide) -> AccessControl {
        AccessControl {
            side,
            learner_common_name: "learner".into(),
            robots: BTreeMap::from([(0, "robot-0".into()), (7, "jackal \"7\"".into())]),
        }
    }

    #[test]
    fn the_rules_parse_as_zenoh_config() {
        for side in [AccessSide::Learner, AccessSide::Robot(7)] {
            let mut config = zenoh::Config::default();
            config
                .insert_json5("access_control", &fleet(side).to_json5())
                .unwrap();
        }
    }

    #[test]
    fn a_robot_may_publish_only_under_its_own_id() {
        let json = fleet(AccessSide::Learner).to_json5();
        assert!(json.contains("\"selfi/*/7/transitions\""), "{json}");
        assert!(
            json.contains(r#"cert_common_names: ["jackal \"7\""]"#),
            "{json}"
        );
        let [put, ..] = row(Direction::RobotToLearner, 7);
        assert_eq!(put.0, &["put"]);
        assert!(
            put.1.iter().all(|k| k.starts_with("selfi/*/7/")),
            "{:?}",
            put.1
        );
        // Only the learner's direction puts on the learner's keys.
        let [put, ..] = row(Direction::LearnerToRobot, 7);
        assert!(put.1.contains(&"selfi/*/policy/actor".to_string()));
        // A robot admits the learner alone.
        let json = fleet(AccessSide::Robot(7)).to_json5();
        assert!(json.contains(r#"cert_common_names: ["learner"]"#), "{json}");
        assert!(!json.contains("robot-0"), "{json}");
    }
}
