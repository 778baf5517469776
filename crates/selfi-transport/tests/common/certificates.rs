//! A throw-away fleet PKI for the security tests: a CA, certificates it
//! signs (ECDSA P-256, as `docs/security.md`'s openssl commands make), and
//! the fleet's security file, in a fresh folder under the system's temp
//! directory that is removed when the value is dropped.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};

use rcgen::{
    BasicConstraints, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa, Issuer, KeyPair,
    date_time_ymd,
};

/// A certificate and its key on disk.
#[derive(Debug, Clone)]
pub struct Issued {
    pub certificate: PathBuf,
    pub private_key: PathBuf,
}

/// A CA (its certificate `ca.pem` in `dir`) and the certificates it issues.
pub struct TestPki {
    pub dir: PathBuf,
    pub ca_certificate: PathBuf,
    issuer: Issuer<'static, KeyPair>,
}

impl std::fmt::Debug for TestPki {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TestPki").field("dir", &self.dir).finish()
    }
}

static NEXT: AtomicU32 = AtomicU32::new(0);

impl TestPki {
    /// A new CA with common name `name`, in a new folder.
    pub fn new(name: &str) -> Self {
        let dir = std::env::temp_dir().join(format!(
            "selfi-security-{name}-{}-{}",
            std::process::id(),
            NEXT.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let key = KeyPair::generate().unwrap();
        let mut params = CertificateParams::new(Vec::<String>::new()).unwrap();
        params.distinguished_name.push(DnType::CommonName, name);
        params.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
        let cert = params.self_signed(&key).unwrap();
        let ca_certificate = dir.join("ca.pem");
        std::fs::write(&ca_certificate, cert.pem()).unwrap();
        Self {
            dir,
            ca_certificate,
            issuer: Issuer::new(params, key),
        }
    }

    /// A certificate for `common_name` with subject alternative names
    /// `sans` (IP addresses or DNS names), as `<stem>.pem` and
    /// `<stem>-key.pem`.
    pub fn issue(&self, stem: &str, common_name: &str, sans: &[&str]) -> Issued {
        self.issue_with(stem, common_name, sans, |_| {})
    }

    /// The same, with `edit` applied to the parameters first (e.g. to make
    /// it expired).
    pub fn issue_with(
        &self,
        stem: &str,
        common_name: &str,
        sans: &[&str],
        edit: impl FnOnce(&mut CertificateParams),
    ) -> Issued {
        let key = KeyPair::generate().unwrap();
        let sans: Vec<String> = sans.iter().map(|s| s.to_string()).collect();
        let mut params = CertificateParams::new(sans).unwrap();
        params
            .distinguished_name
            .push(DnType::CommonName, common_name);
        params.extended_key_usages = vec![
            ExtendedKeyUsagePurpose::ServerAuth,
            ExtendedKeyUsagePurpose::ClientAuth,
        ];
        edit(&mut params);
        let cert = params.signed_by(&key, &self.issuer).unwrap();
        let issued = Issued {
            certificate: self.dir.join(format!("{stem}.pem")),
            private_key: self.dir.join(format!("{stem}-key.pem")),
        };
        std::fs::write(&issued.certificate, cert.pem()).unwrap();
        std::fs::write(&issued.private_key, key.serialize_pem()).unwrap();
        issued
    }

    /// Certificates for the learner (`learner`, for `127.0.0.1`) and robots
    /// `robots` (`robot-<id>`), and the fleet's security file listing them;
    /// returns the file's path.
    pub fn fleet_file(&self, robots: &[u32]) -> PathBuf {
        self.issue("learner", "learner", &["127.0.0.1", "localhost"]);
        let mut text = String::from(
            "ca_certificate = \"ca.pem\"\n\n[learner]\ncommon_name = \"learner\"\n\
             certificate = \"learner.pem\"\nprivate_key = \"learner-key.pem\"\n",
        );
        for id in robots {
            self.issue(&format!("robot-{id}"), &format!("robot-{id}"), &[]);
            text.push_str(&format!(
                "\n[robots.{id}]\ncommon_name = \"robot-{id}\"\ncertificate = \"robot-{id}.pem\"\n\
                 private_key = \"robot-{id}-key.pem\"\n"
            ));
        }
        let path = self.dir.join("fleet-security.toml");
        std::fs::write(&path, text).unwrap();
        path
    }

    /// A path in this PKI's folder.
    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }
}

impl Drop for TestPki {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// An expired validity period (2001-2002), for [`TestPki::issue_with`].
pub fn expired(params: &mut CertificateParams) {
    params.not_before = date_time_ymd(2001, 1, 1);
    params.not_after = date_time_ymd(2002, 1, 1);
}

/// `path` as a JSON string for a hand-written zenoh config.
pub fn json_path(path: &Path) -> String {
    format!("{:?}", path.display().to_string())
}
