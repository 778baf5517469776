//! What one session needs to take part in a secured fleet: mutual TLS
//! with the fleet's CA and this process's certificate, and optionally the
//! fleet's access control ([`AccessControl`]).

use std::path::Path;

use base64::Engine;
use base64::engine::general_purpose::STANDARD;

use crate::zenoh_link::access_control::{AccessControl, AccessSide, json_string};
use crate::zenoh_link::pem_files::{CertificateFile, PrivateKeyFile};
use crate::zenoh_link::security_error::SecurityError;

/// Mutual TLS (and access control) for one session.
///
/// Every endpoint of a session with security is `tls/<host>:<port>`; each
/// side presents its certificate and accepts only peers whose certificate
/// the fleet's CA signed (TLS 1.3, `enable_mtls`). The connecting side also
/// checks that the listener's certificate names the host it dialled
/// (`verify_name_on_connect`, default `true`): the learner's certificate
/// needs the learner's address or host name as a subject alternative name.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SessionSecurity {
    ca: CertificateFile,
    certificate: CertificateFile,
    private_key: PrivateKeyFile,
    /// Check that the listener's certificate names the dialled host
    /// (default: `true`).
    pub verify_name_on_connect: bool,
    /// Access control to install (default: none; the learner's and robots'
    /// sessions from a `FleetSecurity` file have it).
    pub access: Option<AccessControl>,
}

impl SessionSecurity {
    /// Reads the fleet's CA certificate, this process's certificate and its
    /// private key (PEM files), and checks them: the certificate is valid
    /// now and signed by the CA, and the key belongs to it.
    ///
    /// # Errors
    ///
    /// A [`SecurityError`] naming the file and what is wrong with it.
    pub fn load(ca: &Path, certificate: &Path, private_key: &Path) -> Result<Self, SecurityError> {
        let ca = CertificateFile::load("CA certificate", ca)?;
        let certificate = CertificateFile::load("certificate", certificate)?;
        certificate.check_issued_by(&ca)?;
        let private_key = PrivateKeyFile::load(private_key)?;
        private_key.check_belongs_to(&certificate)?;
        Ok(Self {
            ca,
            certificate,
            private_key,
            verify_name_on_connect: true,
            access: None,
        })
    }

    /// With `access` installed in the session.
    pub fn with_access_control(mut self, access: AccessControl) -> Self {
        self.access = Some(access);
        self
    }

    /// The same, without access control (e.g. in client mode, where the
    /// peer is a router and the rules belong in the router's config).
    pub fn without_access_control(mut self) -> Self {
        self.access = None;
        self
    }

    /// This process's certificate.
    pub fn certificate(&self) -> &CertificateFile {
        &self.certificate
    }

    /// The fleet's CA certificate.
    pub fn ca(&self) -> &CertificateFile {
        &self.ca
    }

    /// `(key, JSON5 value)` pairs for zenoh's config: the PEM files as
    /// base64 (the bytes checked by [`Self::load`]), mTLS on, and the
    /// access control if any.
    pub(crate) fn config_entries(&self) -> Vec<(&'static str, String)> {
        let b64 = |bytes: &[u8]| json_string(&STANDARD.encode(bytes));
        let cert = b64(self.certificate.pem());
        let key = b64(self.private_key.pem());
        let mut entries = vec![
            (
                "transport/link/tls/root_ca_certificate_base64",
                b64(self.ca.pem()),
            ),
            ("transport/link/tls/listen_certificate_base64", cert.clone()),
            ("transport/link/tls/listen_private_key_base64", key.clone()),
            ("transport/link/tls/connect_certificate_base64", cert),
            ("transport/link/tls/connect_private_key_base64", key),
            ("transport/link/tls/enable_mtls", "true".into()),
            (
                "transport/link/tls/verify_name_on_connect",
                self.verify_name_on_connect.to_string(),
            ),
        ];
        if let Some(access) = &self.access {
            entries.push(("access_control", access.to_json5()));
        }
        entries
    }

    /// `mutual TLS as `CN` (CA file)[, access control for ...]`, for messages.
    pub fn describe(&self) -> String {
        let cn = self
            .certificate
            .common_name()
            .unwrap_or_else(|| "no common name".into());
        let access = match &self.access {
            None => String::new(),
            Some(a) => match a.side {
                AccessSide::Learner => format!(", access control for {} robot(s)", a.robots.len()),
                AccessSide::Robot(_) => format!(
                    ", access control admitting the learner `{}` alone",
                    a.learner_common_name
                ),
            },
        };
        format!(
            "mutual TLS as `{cn}` (CA {}){access}",
            self.ca.path().display()
        )
    }
}
