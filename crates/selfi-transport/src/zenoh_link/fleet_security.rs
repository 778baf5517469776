//! A fleet's security file: one TOML file, written once for the whole
//! fleet and copied to every machine, that names the fleet's CA, the
//! common name of the learner's certificate and of each robot's, and where
//! each process finds its own certificate and key (docs/security.md):
//!
//! ```toml
//! ca_certificate = "ca.pem"          # relative paths: to this file's folder
//! # verify_name_on_connect = true    # default
//!
//! [learner]
//! common_name = "learner"
//! certificate = "learner.pem"        # needed only where the learner runs
//! private_key = "learner-key.pem"
//!
//! [robots.0]
//! common_name = "robot-0"
//! certificate = "robot-0.pem"        # needed only on robot 0
//! private_key = "robot-0-key.pem"
//!
//! [robots.1]
//! common_name = "robot-1"
//! ```
//!
//! The learner's session ([`FleetSecurity::learner_session`]) presents the
//! learner's certificate and installs access control for every listed
//! robot; robot `R`'s ([`FleetSecurity::robot_session`]) presents robot
//! `R`'s and admits the learner's common name alone. Each checks that its
//! certificate carries the common name its entry gives, so a robot started
//! with another robot's id or certificate stops with an error before it
//! connects.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::keys::parse_robot_id;
use crate::zenoh_link::access_control::{AccessControl, AccessSide};
use crate::zenoh_link::pem_files::CertificateFile;
use crate::zenoh_link::security_error::SecurityError;
use crate::zenoh_link::session_security::SessionSecurity;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileContents {
    ca_certificate: PathBuf,
    #[serde(default = "default_verify_name")]
    verify_name_on_connect: bool,
    learner: Party,
    #[serde(default)]
    robots: BTreeMap<String, Party>,
}

fn default_verify_name() -> bool {
    true
}

/// One certificate holder of the fleet: the learner or a robot.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Party {
    /// The subject common name of its certificate (what access control
    /// matches).
    pub common_name: String,
    /// Its certificate (PEM; needed only where it runs).
    pub certificate: Option<PathBuf>,
    /// Its private key (PEM, unencrypted; needed only where it runs).
    pub private_key: Option<PathBuf>,
}

/// A fleet's security file, parsed and checked (paths resolved).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FleetSecurity {
    path: PathBuf,
    /// The fleet's CA certificate (PEM).
    pub ca_certificate: PathBuf,
    /// Whether a robot checks that the learner's certificate names the host
    /// it dialled (default: `true`).
    pub verify_name_on_connect: bool,
    /// The learner.
    pub learner: Party,
    /// The robots, by id.
    pub robots: BTreeMap<u32, Party>,
}

impl FleetSecurity {
    /// Reads and checks the security file at `path`.
    ///
    /// # Errors
    ///
    /// A [`SecurityError`] naming the file and the field.
    pub fn load(path: &Path) -> Result<Self, SecurityError> {
        let text = std::fs::read_to_string(path).map_err(|e| SecurityError::Read {
            what: "security file",
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        Self::parse(&text, path)
    }

    /// Parses `text` as the security file at `path` (relative paths in it
    /// are resolved against `path`'s folder).
    ///
    /// # Errors
    ///
    /// A [`SecurityError`] naming the file and the field.
    pub fn parse(text: &str, path: &Path) -> Result<Self, SecurityError> {
        let contents: FileContents = toml::from_str(text).map_err(|e| SecurityError::File {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        let field = |field: String, reason: String| SecurityError::Field {
            path: path.to_path_buf(),
            field,
            reason,
        };
        let base = path.parent().unwrap_or(Path::new(""));
        let resolve = |p: PathBuf| if p.is_absolute() { p } else { base.join(p) };
        let resolve_party = |p: Party| Party {
            common_name: p.common_name,
            certificate: p.certificate.map(resolve),
            private_key: p.private_key.map(resolve),
        };
        let mut robots = BTreeMap::new();
        for (key, party) in contents.robots {
            let id = parse_robot_id(&key)
                .map_err(|e| field(format!("robots.{key}"), format!("not a robot id ({e})")))?;
            robots.insert(id, resolve_party(party));
        }
        let security = Self {
            path: path.to_path_buf(),
            ca_certificate: resolve(contents.ca_certificate),
            verify_name_on_connect: contents.verify_name_on_connect,
            learner: resolve_party(contents.learner),
            robots,
        };
        security.check_common_names()?;
        Ok(security)
    }

    /// Common names: non-empty, printable, one holder each.
    fn check_common_names(&self) -> Result<(), SecurityError> {
        let mut seen: BTreeMap<&str, String> = BTreeMap::new();
        for (entry, party) in self.parties() {
            let cn = party.common_name.as_str();
            let bad = |reason: String| SecurityError::Field {
                path: self.path.clone(),
                field: format!("{entry}.common_name"),
                reason,
            };
            if cn.trim().is_empty() {
                return Err(bad("is empty".into()));
            }
            if cn.chars().any(char::is_control) {
                return Err(bad("has a control character".into()));
            }
            if let Some(other) = seen.insert(cn, entry.clone()) {
                return Err(bad(format!("`{cn}` is also the common name of [{other}]")));
            }
        }
        Ok(())
    }

    /// `(entry name, party)`: `learner`, then `robots.<id>` in id order.
    fn parties(&self) -> impl Iterator<Item = (String, &Party)> {
        std::iter::once(("learner".to_string(), &self.learner)).chain(
            self.robots
                .iter()
                .map(|(id, p)| (format!("robots.{id}"), p)),
        )
    }

    /// The file this was read from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The access control of the fleet as `side` installs it.
    pub fn access_control(&self, side: AccessSide) -> AccessControl {
        AccessControl {
            side,
            learner_common_name: self.learner.common_name.clone(),
            robots: self
                .robots
                .iter()
                .map(|(id, p)| (*id, p.common_name.clone()))
                .collect(),
        }
    }

    /// The learner's session: its certificate (checked against
    /// `[learner].common_name`) and access control for every robot listed.
    ///
    /// # Errors
    ///
    /// A [`SecurityError`]: no robots listed, the learner's certificate or
    /// key not set or unusable, or a certificate with another common name.
    pub fn learner_session(&self) -> Result<SessionSecurity, SecurityError> {
        if self.robots.is_empty() {
            return Err(SecurityError::Field {
                path: self.path.clone(),
                field: "robots".into(),
                reason: "no [robots.<id>] entry: access control would admit nobody".into(),
            });
        }
        self.session("learner", &self.learner, AccessSide::Learner)
    }

    /// Robot `robot_id`'s session: its certificate (checked against
    /// `[robots.<robot_id>].common_name`) and access control that admits
    /// the learner's common name alone.
    ///
    /// # Errors
    ///
    /// A [`SecurityError`]: the robot not listed, its certificate or key not
    /// set or unusable, or a certificate with another common name (e.g.
    /// another robot's).
    pub fn robot_session(&self, robot_id: u32) -> Result<SessionSecurity, SecurityError> {
        let Some(party) = self.robots.get(&robot_id) else {
            let listed: Vec<String> = self.robots.keys().map(u32::to_string).collect();
            return Err(SecurityError::UnknownRobot {
                path: self.path.clone(),
                robot_id,
                listed: if listed.is_empty() {
                    "none".into()
                } else {
                    listed.join(", ")
                },
            });
        };
        self.session(
            &format!("robots.{robot_id}"),
            party,
            AccessSide::Robot(robot_id),
        )
    }

    fn session(
        &self,
        entry: &str,
        party: &Party,
        side: AccessSide,
    ) -> Result<SessionSecurity, SecurityError> {
        let needed = |field: &str, value: &Option<PathBuf>| {
            value.clone().ok_or_else(|| SecurityError::Field {
                path: self.path.clone(),
                field: format!("{entry}.{field}"),
                reason: format!("not set: [{entry}]'s own {field} is needed where it runs"),
            })
        };
        let certificate = needed("certificate", &party.certificate)?;
        let private_key = needed("private_key", &party.private_key)?;
        let mut session = SessionSecurity::load(&self.ca_certificate, &certificate, &private_key)?;
        self.check_common_name(entry, party, session.certificate())?;
        session.verify_name_on_connect = self.verify_name_on_connect;
        Ok(session.with_access_control(self.access_control(side)))
    }

    fn check_common_name(
        &self,
        entry: &str,
        party: &Party,
        certificate: &CertificateFile,
    ) -> Result<(), SecurityError> {
        let found = certificate.common_name();
        if found.as_deref() == Some(party.common_name.as_str()) {
            return Ok(());
        }
        let owner = found.as_deref().and_then(|cn| {
            self.parties()
                .find(|(_, p)| p.common_name == cn)
                .map(|(e, _)| e)
        });
        let hint = match owner.as_deref() {
            Some("learner") => " (it is the learner's)".to_string(),
            Some(other) if entry.starts_with("robots.") => {
                format!(" (it is [{other}]'s: is --robot-id right?)")
            }
            Some(other) => format!(" (it is [{other}]'s)"),
            None => String::new(),
        };
        Err(SecurityError::CommonName {
            path: certificate.path().to_path_buf(),
            found: found.map_or_else(
                || "no common name".into(),
                |cn| format!("common name `{cn}`"),
            ),
            entry: entry.to_string(),
            expected: party.common_name.clone(),
            hint,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<FleetSecurity, SecurityError> {
        FleetSecurity::parse(text, Path::new("/etc/selfi/fleet-security.toml"))
    }

    const GOOD: &str = r#"
        ca_certificate = "ca.pem"
        [learner]
        common_name = "learner"
        certificate = "/abs/learner.pem"
        [robots.0]
        common_name = "robot-0"
        [robots.12]
        common_name = "robot-12"
    "#;

    #[test]
    fn a_fleet_file_parses_with_paths_beside_it() {
        let s = parse(GOOD).unwrap();
        assert_eq!(s.ca_certificate, Path::new("/etc/selfi/ca.pem"));
        assert_eq!(
            s.learner.certificate.as_deref(),
            Some(Path::new("/abs/learner.pem"))
        );
        assert!(s.verify_name_on_connect);
        assert_eq!(s.robots.keys().copied().collect::<Vec<_>>(), vec![0, 12]);
        let acl = s.access_control(AccessSide::Learner);
        assert_eq!(acl.robots[&12], "robot-12");
    }

    #[test]
    fn bad_fleet_files_name_the_field() {
        for (text, says) in [
            (GOOD.replace("[robots.12]", "[robots.012]"), "robots.012"),
            (GOOD.replace("robot-12", "robot-0"), "robots.12.common_name"),
            (GOOD.replace("\"learner\"", "\"\""), "learner.common_name"),
            (GOOD.replace("ca_certificate", "ca_cert"), "ca_cert"),
            (GOOD.replace("[learner]", "[lerner]"), "lerner"),
        ] {
            let e = parse(&text).unwrap_err().to_string();
            assert!(
                e.contains(says) && e.contains("fleet-security.toml"),
                "{says}: {e}"
            );
        }
    }

    #[test]
    fn a_session_needs_its_own_certificate_and_a_listed_robot() {
        let s = parse(GOOD).unwrap();
        let e = s.robot_session(3).unwrap_err().to_string();
        assert!(e.contains("robot 3") && e.contains("listed: 0, 12"), "{e}");
        let e = s.robot_session(0).unwrap_err().to_string();
        assert!(
            e.contains("robots.0.certificate") && e.contains("not set"),
            "{e}"
        );
        let e = s.learner_session().unwrap_err().to_string();
        assert!(e.contains("learner.private_key"), "{e}");
    }
}
