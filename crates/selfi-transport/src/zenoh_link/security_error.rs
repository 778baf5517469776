//! Why a fleet's security configuration (its file, certificates and keys)
//! cannot be used — found before any session opens, so that a wrong path or
//! a certificate for another robot names itself instead of surfacing as a
//! connection that never comes up.

use std::path::PathBuf;

use thiserror::Error;

/// A security file, certificate or private key that cannot be used.
#[derive(Debug, Error)]
pub enum SecurityError {
    /// A file that cannot be read (missing, permissions).
    #[error("{what} {}: {reason}", path.display())]
    Read {
        /// `security file`, `CA certificate`, `certificate` or `private key`.
        what: &'static str,
        /// The file.
        path: PathBuf,
        /// The system's error.
        reason: String,
    },
    /// A security file that is not valid TOML or has an unknown or
    /// mistyped field (the TOML error names the field and the line).
    #[error("security file {}: {reason}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What is wrong, as the TOML parser says it.
        reason: String,
    },
    /// A field whose value cannot be used (e.g. an empty or repeated common
    /// name, a robot id that is not a `u32`).
    #[error("security file {}: `{field}`: {reason}", path.display())]
    Field {
        /// The file.
        path: PathBuf,
        /// The field, e.g. `robots.3.common_name`.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A robot id the security file has no `[robots.<id>]` entry for.
    #[error(
        "security file {}: robot {robot_id} has no [robots.{robot_id}] entry (listed: {listed})",
        path.display()
    )]
    UnknownRobot {
        /// The file.
        path: PathBuf,
        /// The robot id asked for.
        robot_id: u32,
        /// The ids it lists, comma-separated (or `none`).
        listed: String,
    },
    /// A PEM file without a usable certificate or key in it.
    #[error("{what} {}: {reason}", path.display())]
    Pem {
        /// `CA certificate`, `certificate` or `private key`.
        what: &'static str,
        /// The file.
        path: PathBuf,
        /// What is wrong (no PEM block, not X.509, unsupported key type).
        reason: String,
    },
    /// A certificate the fleet's CA did not sign (peers would refuse it).
    #[error(
        "certificate {} is not signed by the fleet CA {}: {reason}",
        path.display(),
        ca.display()
    )]
    NotSignedByCa {
        /// The certificate.
        path: PathBuf,
        /// The CA certificate file.
        ca: PathBuf,
        /// The signature check's error.
        reason: String,
    },
    /// A certificate outside its validity period now.
    #[error("certificate {} is not valid now: valid from {not_before} to {not_after}", path.display())]
    NotValidNow {
        /// The certificate.
        path: PathBuf,
        /// Start of validity.
        not_before: String,
        /// End of validity.
        not_after: String,
    },
    /// A certificate whose subject common name is not the one the security
    /// file gives this role (e.g. robot 1's certificate on robot 0).
    #[error(
        "certificate {} has {found}, but [{entry}] says common_name = \"{expected}\"{hint}",
        path.display()
    )]
    CommonName {
        /// The certificate.
        path: PathBuf,
        /// `` common name `robot-1` `` or `no common name`.
        found: String,
        /// The entry, `learner` or `robots.<id>`.
        entry: String,
        /// The common name the entry gives.
        expected: String,
        /// A hint such as `` (it is robot 1's: is --robot-id right?) ``.
        hint: String,
    },
    /// A private key that does not belong to its certificate.
    #[error(
        "private key {} does not belong to certificate {} (their public keys differ)",
        key.display(),
        certificate.display()
    )]
    KeyMismatch {
        /// The private key file.
        key: PathBuf,
        /// The certificate file.
        certificate: PathBuf,
    },
}
