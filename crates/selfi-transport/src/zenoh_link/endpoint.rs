//! A Zenoh endpoint this build can use: `tcp/<host>:<port>`, or
//! `tls/<host>:<port>` for a session with security (the only transports
//! compiled in), checked before any session is opened so that a typo names
//! itself instead of surfacing as a connection timeout.

use std::fmt;
use std::str::FromStr;

use crate::zenoh_link::zenoh_link_error::ZenohLinkError;

/// The link protocol of an endpoint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Protocol {
    /// Plain TCP (`tcp/`): no encryption, no authentication.
    Tcp,
    /// TLS 1.3 over TCP (`tls/`): needs a session with security
    /// (`ZenohOptions::security`).
    Tls,
}

impl Protocol {
    /// `tcp` or `tls`.
    pub fn name(self) -> &'static str {
        match self {
            Protocol::Tcp => "tcp",
            Protocol::Tls => "tls",
        }
    }
}

/// A validated `tcp/<host>:<port>` or `tls/<host>:<port>` endpoint (`host`
/// a name, an IPv4 address or a bracketed IPv6 address; port `0` asks the
/// system for a free one when listening).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Endpoint {
    protocol: Protocol,
    host: String,
    port: u16,
}

impl Endpoint {
    /// `tcp/<host>:<port>`.
    ///
    /// # Errors
    ///
    /// [`ZenohLinkError::BadEndpoint`] naming the endpoint and what is wrong.
    pub fn tcp(host: &str, port: u16) -> Result<Self, ZenohLinkError> {
        format!("tcp/{host}:{port}").parse()
    }

    /// `tls/<host>:<port>`.
    ///
    /// # Errors
    ///
    /// [`ZenohLinkError::BadEndpoint`] naming the endpoint and what is wrong.
    pub fn tls(host: &str, port: u16) -> Result<Self, ZenohLinkError> {
        format!("tls/{host}:{port}").parse()
    }

    /// The link protocol.
    pub fn protocol(&self) -> Protocol {
        self.protocol
    }

    /// The host part (e.g. `127.0.0.1`).
    pub fn host(&self) -> &str {
        &self.host
    }

    /// The TCP port.
    pub fn port(&self) -> u16 {
        self.port
    }
}

impl FromStr for Endpoint {
    type Err = ZenohLinkError;

    fn from_str(text: &str) -> Result<Self, ZenohLinkError> {
        let bad = |reason: &str| ZenohLinkError::BadEndpoint {
            endpoint: crate::excerpt::excerpt(text),
            reason: reason.to_string(),
        };
        let (protocol, address) = match text.split_once('/') {
            Some(("tcp", address)) => (Protocol::Tcp, address),
            Some(("tls", address)) => (Protocol::Tls, address),
            Some((proto, _)) => {
                return Err(bad(&format!(
                    "transport `{}` is not built in (only `tcp/<host>:<port>` and `tls/<host>:<port>`)",
                    crate::excerpt::excerpt(proto)
                )));
            }
            None => {
                return Err(bad(
                    "expected `tcp/<host>:<port>`, e.g. `tcp/127.0.0.1:7447` (or `tls/...`)",
                ));
            }
        };
        if address.contains(['#', '?', '/', ' ']) {
            return Err(bad("endpoint options and paths are not supported"));
        }
        let Some((host, port)) = address.rsplit_once(':') else {
            return Err(bad("the port is missing (`tcp/<host>:<port>`)"));
        };
        if host.is_empty() {
            return Err(bad("the host is empty"));
        }
        if host.contains(':') && !(host.starts_with('[') && host.ends_with(']')) {
            return Err(bad(
                "an IPv6 host must be in brackets, e.g. `tcp/[::1]:7447`",
            ));
        }
        let port = port
            .parse::<u16>()
            .map_err(|_| bad("the port must be a number from 0 to 65535"))?;
        Ok(Self {
            protocol,
            host: host.to_string(),
            port,
        })
    }
}

impl fmt::Display for Endpoint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}:{}", self.protocol.name(), self.host, self.port)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tcp_endpoints_parse_and_print_back() {
        for text in [
            "tcp/127.0.0.1:7447",
            "tcp/[::1]:0",
            "tcp/learner.lab:65535",
            "tls/learner.lab:7447",
        ] {
            let e: Endpoint = text.parse().unwrap();
            assert_eq!(e.to_string(), text);
        }
        assert_eq!(Endpoint::tcp("127.0.0.1", 7447).unwrap().port(), 7447);
        let tls = Endpoint::tls("127.0.0.1", 7447).unwrap();
        assert_eq!(tls.protocol(), Protocol::Tls);
        assert_eq!(tls.to_string(), "tls/127.0.0.1:7447");
    }

    #[test]
    fn bad_endpoints_say_what_is_wrong() {
        for (text, says) in [
            ("127.0.0.1:7447", "expected `tcp/<host>:<port>`"),
            ("udp/127.0.0.1:7447", "transport `udp` is not built in"),
            ("tcp/127.0.0.1", "port is missing"),
            ("tcp/:7447", "host is empty"),
            ("tcp/127.0.0.1:74470", "0 to 65535"),
            ("tcp/::1:7447", "in brackets"),
            ("tcp/127.0.0.1:7447#iface=lo", "options"),
        ] {
            let e = text.parse::<Endpoint>().unwrap_err().to_string();
            assert!(e.contains(says) && e.contains(text), "{text}: {e}");
        }
    }
}
