//! How a link joins the Zenoh network: peer mode on explicit endpoints by
//! default (no router, multicast scouting off), a router by config, and
//! optionally mutual TLS with access control ([`SessionSecurity`],
//! docs/security.md).

use crate::zenoh_link::endpoint::{Endpoint, Protocol};
use crate::zenoh_link::session_security::SessionSecurity;
use crate::zenoh_link::zenoh_link_error::ZenohLinkError;

/// The Zenoh session mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SessionMode {
    /// Peers talk to each other directly over the endpoints they listen on
    /// and connect to (default: the learner listens, robots connect).
    #[default]
    Peer,
    /// Everything goes through a Zenoh router (`zenohd`) at the `connect`
    /// endpoints; nothing listens.
    Client,
}

impl std::str::FromStr for SessionMode {
    type Err = ZenohLinkError;

    fn from_str(s: &str) -> Result<Self, ZenohLinkError> {
        match s {
            "peer" => Ok(SessionMode::Peer),
            "client" => Ok(SessionMode::Client),
            other => Err(ZenohLinkError::Options(format!(
                "mode `{}` is not `peer` or `client`",
                crate::excerpt::excerpt(other)
            ))),
        }
    }
}

/// Where a session listens and connects.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ZenohOptions {
    /// Session mode (default: [`SessionMode::Peer`]).
    pub mode: SessionMode,
    /// Endpoints to listen on (default: none; the learner's command listens
    /// on `tcp/127.0.0.1:7447`).
    pub listen: Vec<Endpoint>,
    /// Endpoints to connect to (default: none; a robot connects to the
    /// learner's, a client to its router). A peer retries an endpoint that
    /// is not up yet every `connect_retry_ms` until it is.
    pub connect: Vec<Endpoint>,
    /// Multicast scouting, to find peers on the local network without
    /// endpoints (default: `false`: explicit endpoints only).
    pub multicast_scouting: bool,
    /// Longest wait between two attempts to reach a `connect` endpoint
    /// (default: `500` ms).
    pub connect_retry_ms: u64,
    /// Mutual TLS and access control (default: none: plain TCP, anyone who
    /// reaches an endpoint may talk). With it every endpoint must be
    /// `tls/<host>:<port>`; without it none may be.
    pub security: Option<SessionSecurity>,
}

impl Default for ZenohOptions {
    fn default() -> Self {
        Self {
            mode: SessionMode::Peer,
            listen: Vec::new(),
            connect: Vec::new(),
            multicast_scouting: false,
            connect_retry_ms: 500,
            security: None,
        }
    }
}

impl ZenohOptions {
    /// A peer that listens on `listen` (the learner).
    pub fn listening(listen: Endpoint) -> Self {
        Self {
            listen: vec![listen],
            ..Self::default()
        }
    }

    /// A peer that connects to `connect` (a robot).
    pub fn connecting(connect: Endpoint) -> Self {
        Self {
            connect: vec![connect],
            ..Self::default()
        }
    }

    /// With `security` (mutual TLS, and its access control if any).
    pub fn with_security(mut self, security: SessionSecurity) -> Self {
        self.security = Some(security);
        self
    }

    /// Checks that the session can reach anyone, and that its endpoints
    /// and security agree.
    ///
    /// # Errors
    ///
    /// [`ZenohLinkError::Options`] saying what is missing or inconsistent.
    pub fn validate(&self) -> Result<(), ZenohLinkError> {
        let wanted = if self.security.is_some() {
            Protocol::Tls
        } else {
            Protocol::Tcp
        };
        if let Some(e) = self
            .listen
            .iter()
            .chain(&self.connect)
            .find(|e| e.protocol() != wanted)
        {
            return Err(ZenohLinkError::Options(match wanted {
                Protocol::Tls => format!(
                    "endpoint `{e}`: with a security configuration every endpoint must be `tls/<host>:<port>`"
                ),
                Protocol::Tcp => format!(
                    "endpoint `{e}`: a `tls/` endpoint needs a security configuration (certificates)"
                ),
            }));
        }
        if self.mode == SessionMode::Client
            && self.security.as_ref().is_some_and(|s| s.access.is_some())
        {
            return Err(ZenohLinkError::Options(
                "access control by certificate needs peer mode: in client mode the peer is the \
                 router, so the rules belong in the router's config (docs/security.md)"
                    .into(),
            ));
        }
        match self.mode {
            SessionMode::Peer
                if self.listen.is_empty()
                    && self.connect.is_empty()
                    && !self.multicast_scouting =>
            {
                Err(ZenohLinkError::Options(
                    "a peer needs an endpoint to listen on or connect to (or multicast scouting)"
                        .into(),
                ))
            }
            SessionMode::Client if self.connect.is_empty() => Err(ZenohLinkError::Options(
                "client mode needs the router's endpoint to connect to".into(),
            )),
            SessionMode::Client if !self.listen.is_empty() => Err(ZenohLinkError::Options(
                "client mode does not listen: drop the listen endpoints".into(),
            )),
            _ if self.connect_retry_ms == 0 => Err(ZenohLinkError::Options(
                "connect_retry_ms: must be at least 1".into(),
            )),
            _ => Ok(()),
        }
    }

    /// The Zenoh configuration of these options.
    ///
    /// # Errors
    ///
    /// [`ZenohLinkError::Options`] if they are invalid.
    pub fn to_config(&self) -> Result<zenoh::Config, ZenohLinkError> {
        self.validate()?;
        let list = |e: &[Endpoint]| {
            let quoted: Vec<String> = e.iter().map(|e| format!("\"{e}\"")).collect();
            format!("[{}]", quoted.join(","))
        };
        let mode = match self.mode {
            SessionMode::Peer => "\"peer\"",
            SessionMode::Client => "\"client\"",
        };
        let retry = format!(
            "{{period_init_ms: 50, period_max_ms: {}, period_increase_factor: 2.0}}",
            self.connect_retry_ms
        );
        let mut config = zenoh::Config::default();
        for (key, value) in [
            ("mode", mode),
            ("listen/endpoints", list(&self.listen).as_str()),
            ("connect/endpoints", list(&self.connect).as_str()),
            (
                "scouting/multicast/enabled",
                if self.multicast_scouting {
                    "true"
                } else {
                    "false"
                },
            ),
            ("connect/retry", retry.as_str()),
        ] {
            config
                .insert_json5(key, value)
                .map_err(|e| ZenohLinkError::Options(format!("{key}: {e}")))?;
        }
        for (key, value) in self
            .security
            .iter()
            .flat_map(SessionSecurity::config_entries)
        {
            // Not the value: it holds the private key.
            config
                .insert_json5(key, &value)
                .map_err(|e| ZenohLinkError::Options(format!("{key}: {e}")))?;
        }
        Ok(config)
    }

    /// `listen [..] connect [..]`, for messages.
    pub fn describe(&self) -> String {
        let join = |e: &[Endpoint]| {
            e.iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        };
        format!(
            "{} mode, listen [{}], connect [{}], {}",
            match self.mode {
                SessionMode::Peer => "peer",
                SessionMode::Client => "client",
            },
            join(&self.listen),
            join(&self.connect),
            self.security
                .as_ref()
                .map_or_else(|| "no security".into(), SessionSecurity::describe)
        )
    }
}

/// Opens a session with `options`.
pub(crate) fn open_session(
    options: &ZenohOptions,
    what: &str,
) -> Result<zenoh::Session, ZenohLinkError> {
    use zenoh::Wait;
    let config = options.to_config()?;
    zenoh::open(config)
        .wait()
        .map_err(|e| ZenohLinkError::Open {
            what: format!("{what}, {}", options.describe()),
            reason: e.to_string(),
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn options_without_endpoints_are_refused() {
        assert!(ZenohOptions::default().validate().is_err());
        let client = ZenohOptions {
            mode: SessionMode::Client,
            ..ZenohOptions::default()
        };
        assert!(
            client
                .validate()
                .unwrap_err()
                .to_string()
                .contains("router")
        );
        let ok = ZenohOptions::listening("tcp/127.0.0.1:0".parse().unwrap());
        ok.validate().unwrap();
        ok.to_config().unwrap();
        assert_eq!(
            "client".parse::<SessionMode>().unwrap(),
            SessionMode::Client
        );
        assert!("router".parse::<SessionMode>().is_err());
    }

    #[test]
    fn tls_endpoints_need_security_and_security_needs_them() {
        let tls = ZenohOptions::listening("tls/127.0.0.1:0".parse().unwrap());
        let e = tls.validate().unwrap_err().to_string();
        assert!(
            e.contains("tls/127.0.0.1:0") && e.contains("security"),
            "{e}"
        );
    }
}
