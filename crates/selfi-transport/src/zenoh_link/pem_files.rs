//! The PEM files of a TLS session — the fleet's CA certificate, this
//! process's certificate and its private key — read once and checked the
//! way the peers will check them: the certificate is X.509, signed by the
//! CA, valid now, and carries a subject common name (what the learner's
//! access control matches, the first `CN` of the subject, as zenoh reads
//! it); the key is one rustls can use and belongs to the certificate.
//!
//! The bytes checked here are the bytes zenoh gets (base64 in its config),
//! so a file changed after the check cannot slip through.

use std::fmt;
use std::path::{Path, PathBuf};

use ring::rand::SystemRandom;
use ring::signature::{
    ECDSA_P256_SHA256_ASN1_SIGNING, ECDSA_P384_SHA384_ASN1_SIGNING, EcdsaKeyPair, Ed25519KeyPair,
    KeyPair, RsaKeyPair,
};
use x509_parser::pem::Pem;
use x509_parser::prelude::{FromDer, X509Certificate};

use crate::zenoh_link::security_error::SecurityError;

fn read(what: &'static str, path: &Path) -> Result<Vec<u8>, SecurityError> {
    std::fs::read(path).map_err(|e| SecurityError::Read {
        what,
        path: path.to_path_buf(),
        reason: e.to_string(),
    })
}

/// The PEM blocks of `bytes` (labels and DER contents).
fn pem_blocks(what: &'static str, path: &Path, bytes: &[u8]) -> Result<Vec<Pem>, SecurityError> {
    let bad = |reason: String| SecurityError::Pem {
        what,
        path: path.to_path_buf(),
        reason,
    };
    let blocks = Pem::iter_from_buffer(bytes)
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| bad(format!("not a PEM file ({e})")))?;
    if blocks.is_empty() {
        return Err(bad("no PEM block (`-----BEGIN ...-----`) in it".into()));
    }
    Ok(blocks)
}

/// A PEM file of one or more X.509 certificates.
#[derive(Clone, PartialEq, Eq)]
pub struct CertificateFile {
    path: PathBuf,
    pem: Vec<u8>,
    /// DER of every certificate, in file order (the first is the leaf).
    ders: Vec<Vec<u8>>,
}

impl fmt::Debug for CertificateFile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("CertificateFile")
            .field("path", &self.path)
            .field("certificates", &self.ders.len())
            .finish()
    }
}

impl CertificateFile {
    /// Reads `path` (`what`: `CA certificate` or `certificate`, for errors)
    /// and parses every `CERTIFICATE` block in it.
    ///
    /// # Errors
    ///
    /// [`SecurityError::Read`] or [`SecurityError::Pem`].
    pub fn load(what: &'static str, path: &Path) -> Result<Self, SecurityError> {
        let pem = read(what, path)?;
        let bad = |reason: String| SecurityError::Pem {
            what,
            path: path.to_path_buf(),
            reason,
        };
        let mut ders = Vec::new();
        for block in pem_blocks(what, path, &pem)? {
            if block.label != "CERTIFICATE" {
                continue;
            }
            X509Certificate::from_der(&block.contents)
                .map_err(|e| bad(format!("a CERTIFICATE block is not X.509 ({e})")))?;
            ders.push(block.contents);
        }
        if ders.is_empty() {
            return Err(bad("no CERTIFICATE block in it".into()));
        }
        Ok(Self {
            path: path.to_path_buf(),
            pem,
            ders,
        })
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The file's bytes.
    pub fn pem(&self) -> &[u8] {
        &self.pem
    }

    fn parsed(der: &[u8]) -> X509Certificate<'_> {
        X509Certificate::from_der(der)
            .expect("parsed when loaded")
            .1
    }

    /// The first subject common name of the first certificate (what zenoh
    /// hands to access control), if it has one.
    pub fn common_name(&self) -> Option<String> {
        let cert = Self::parsed(&self.ders[0]);
        cert.subject()
            .iter_common_name()
            .next()
            .and_then(|cn| cn.as_str().ok())
            .map(str::to_string)
    }

    /// Checks that the first certificate is valid now and signed by one of
    /// the certificates of `ca`.
    ///
    /// # Errors
    ///
    /// [`SecurityError::NotValidNow`] or [`SecurityError::NotSignedByCa`].
    pub fn check_issued_by(&self, ca: &CertificateFile) -> Result<(), SecurityError> {
        let cert = Self::parsed(&self.ders[0]);
        let validity = cert.validity();
        if !validity.is_valid() {
            return Err(SecurityError::NotValidNow {
                path: self.path.clone(),
                not_before: validity.not_before.to_string(),
                not_after: validity.not_after.to_string(),
            });
        }
        let mut reason = String::new();
        for der in &ca.ders {
            let issuer = Self::parsed(der);
            match cert.verify_signature(Some(issuer.public_key())) {
                Ok(()) => return Ok(()),
                Err(e) => reason = e.to_string(),
            }
        }
        Err(SecurityError::NotSignedByCa {
            path: self.path.clone(),
            ca: ca.path.clone(),
            reason,
        })
    }

    /// The subject public key of the first certificate (the BIT STRING's
    /// bytes).
    fn public_key(&self) -> Vec<u8> {
        Self::parsed(&self.ders[0])
            .public_key()
            .subject_public_key
            .data
            .to_vec()
    }
}

/// A PEM private key: PKCS#8 (`PRIVATE KEY`: ECDSA P-256/P-384, Ed25519 or
/// RSA), PKCS#1 (`RSA PRIVATE KEY`) or SEC1 (`EC PRIVATE KEY`) — the kinds
/// zenoh's rustls reads.
#[derive(Clone, PartialEq, Eq)]
pub struct PrivateKeyFile {
    path: PathBuf,
    pem: Vec<u8>,
    /// The public key it was found to hold (`None`: SEC1, which ring cannot
    /// read, so its match with the certificate is left to the handshake).
    public_key: Option<Vec<u8>>,
}

impl fmt::Debug for PrivateKeyFile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // Never the key itself.
        f.debug_struct("PrivateKeyFile")
            .field("path", &self.path)
            .finish_non_exhaustive()
    }
}

impl PrivateKeyFile {
    /// Reads and parses the first private-key block of `path`.
    ///
    /// # Errors
    ///
    /// [`SecurityError::Read`] or [`SecurityError::Pem`] (no key block, or
    /// a key type rustls with ring cannot use).
    pub fn load(path: &Path) -> Result<Self, SecurityError> {
        const WHAT: &str = "private key";
        let pem = read(WHAT, path)?;
        let bad = |reason: String| SecurityError::Pem {
            what: WHAT,
            path: path.to_path_buf(),
            reason,
        };
        let blocks = pem_blocks(WHAT, path, &pem)?;
        let Some(block) = blocks.iter().find(|b| b.label.ends_with("PRIVATE KEY")) else {
            return Err(bad(
                "no PRIVATE KEY block in it (is it the certificate?)".into()
            ));
        };
        let public_key = match block.label.as_str() {
            "PRIVATE KEY" => Some(pkcs8_public_key(&block.contents).ok_or_else(|| {
                bad("a PKCS#8 key that is not ECDSA P-256/P-384, Ed25519 or RSA (2048 bits or more)".into())
            })?),
            "RSA PRIVATE KEY" => Some(
                RsaKeyPair::from_der(&block.contents)
                    .map_err(|e| bad(format!("an RSA key ring cannot use ({e})")))?
                    .public_key()
                    .as_ref()
                    .to_vec(),
            ),
            "EC PRIVATE KEY" => None,
            other => {
                return Err(bad(format!(
                    "`{other}` keys are not supported (encrypted keys must be decrypted first)"
                )));
            }
        };
        Ok(Self {
            path: path.to_path_buf(),
            pem,
            public_key,
        })
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The file's bytes.
    pub fn pem(&self) -> &[u8] {
        &self.pem
    }

    /// Checks that this key belongs to `certificate` (skipped for SEC1 keys).
    ///
    /// # Errors
    ///
    /// [`SecurityError::KeyMismatch`].
    pub fn check_belongs_to(&self, certificate: &CertificateFile) -> Result<(), SecurityError> {
        match &self.public_key {
            Some(key) if *key != certificate.public_key() => Err(SecurityError::KeyMismatch {
                key: self.path.clone(),
                certificate: certificate.path.clone(),
            }),
            _ => Ok(()),
        }
    }
}

/// The public key of a PKCS#8 private key of a kind rustls-with-ring signs
/// with, or `None`.
fn pkcs8_public_key(der: &[u8]) -> Option<Vec<u8>> {
    if let Ok(k) = Ed25519KeyPair::from_pkcs8_maybe_unchecked(der) {
        return Some(k.public_key().as_ref().to_vec());
    }
    let rng = SystemRandom::new();
    for alg in [
        &ECDSA_P256_SHA256_ASN1_SIGNING,
        &ECDSA_P384_SHA384_ASN1_SIGNING,
    ] {
        if let Ok(k) = EcdsaKeyPair::from_pkcs8(alg, der, &rng) {
            return Some(k.public_key().as_ref().to_vec());
        }
    }
    RsaKeyPair::from_pkcs8(der)
        .ok()
        .map(|k| k.public_key().as_ref().to_vec())
}
