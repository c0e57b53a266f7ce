//! Where the robot is: `udp://HOST[:PORT][?control_port=PORT]`, parsed into the robot's socket addresses.
//!
//! - `udp://HOST` — HRP-4's split ports: the robot streams sensors from [`HRP4_SENSORS_PORT`] (4444) and
//!   takes control datagrams on [`HRP4_CONTROL_PORT`] (4445).
//! - `udp://HOST:PORT` — the single-socket variant: sensors and control through one port (what
//!   `executor serve-sim --port PORT` serves).
//! - `udp://HOST:PORT?control_port=CPORT` — split ports given explicitly.
//!
//! `HOST` is a name, an IPv4 address or a bracketed IPv6 address (`[::1]`). The controller sends the
//! hello and the init to the sensors port, and control datagrams to the control port.

use std::fmt;
use std::net::{SocketAddr, ToSocketAddrs};

/// The sensors port of HRP-4's onboard link.
pub const HRP4_SENSORS_PORT: u16 = 4444;
/// The control port of HRP-4's onboard link.
pub const HRP4_CONTROL_PORT: u16 = 4445;

/// The robot's end of the link.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RobotAddress {
    /// One socket for everything.
    Single(SocketAddr),
    /// The robot streams sensors from `sensors` (and takes hello and init there) and takes control
    /// datagrams on `control`.
    Split {
        sensors: SocketAddr,
        control: SocketAddr,
    },
}

impl RobotAddress {
    /// Where the robot's sensors come from, and where the hello and init go.
    pub fn sensors(&self) -> SocketAddr {
        match *self {
            RobotAddress::Single(address) => address,
            RobotAddress::Split { sensors, .. } => sensors,
        }
    }

    /// Where control datagrams go.
    pub fn control(&self) -> SocketAddr {
        match *self {
            RobotAddress::Single(address) => address,
            RobotAddress::Split { control, .. } => control,
        }
    }

    /// Parses `udp://HOST[:PORT][?control_port=PORT]` (see the module documentation), resolving
    /// `HOST`.
    pub fn parse(text: &str) -> Result<Self, AddressError> {
        let error = |problem: String| AddressError {
            address: text.to_owned(),
            problem,
        };
        let Some(rest) = text.strip_prefix("udp://") else {
            return Err(error(
                "must start with `udp://` (udp://HOST[:PORT][?control_port=PORT])".into(),
            ));
        };
        let (authority, query) = match rest.split_once('?') {
            Some((authority, query)) => (authority, Some(query)),
            None => (rest, None),
        };
        let authority = authority.strip_suffix('/').unwrap_or(authority);
        let (host, port) = split_host_port(authority).map_err(error)?;
        if host.is_empty() {
            return Err(error("no host".into()));
        }
        let port = port
            .map(|p| parse_port(p, "port"))
            .transpose()
            .map_err(error)?;
        let mut control_port = None;
        if let Some(query) = query {
            for pair in query.split('&').filter(|p| !p.is_empty()) {
                match pair.split_once('=') {
                    Some(("control_port", value)) => {
                        control_port = Some(parse_port(value, "control_port").map_err(error)?);
                    }
                    _ => {
                        return Err(error(format!(
                            "unknown option `{pair}` (the only option is control_port=PORT)"
                        )))
                    }
                }
            }
        }
        let (sensors_port, control_port) = match (port, control_port) {
            (None, None) => (HRP4_SENSORS_PORT, Some(HRP4_CONTROL_PORT)),
            (Some(port), None) => (port, None),
            (None, Some(control)) => (HRP4_SENSORS_PORT, Some(control)),
            (Some(port), Some(control)) => (port, Some(control)),
        };
        let ip = resolve(host, sensors_port).map_err(error)?;
        Ok(match control_port {
            None => RobotAddress::Single(ip),
            Some(control_port) if control_port == sensors_port => RobotAddress::Single(ip),
            Some(control_port) => RobotAddress::Split {
                sensors: ip,
                control: SocketAddr::new(ip.ip(), control_port),
            },
        })
    }
}

impl fmt::Display for RobotAddress {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RobotAddress::Single(address) => write!(f, "udp://{address}"),
            RobotAddress::Split { sensors, control } => {
                write!(f, "udp://{sensors}?control_port={}", control.port())
            }
        }
    }
}

/// An address that does not name a robot.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("robot address `{address}`: {problem}")]
pub struct AddressError {
    pub address: String,
    pub problem: String,
}

fn split_host_port(authority: &str) -> Result<(&str, Option<&str>), String> {
    if let Some(bracketed) = authority.strip_prefix('[') {
        let Some((host, after)) = bracketed.split_once(']') else {
            return Err("`[` without `]` around an IPv6 host".into());
        };
        return match after {
            "" => Ok((host, None)),
            _ => match after.strip_prefix(':') {
                Some(port) => Ok((host, Some(port))),
                None => Err(format!("unexpected `{after}` after the IPv6 host")),
            },
        };
    }
    match authority.split_once(':') {
        Some((host, port)) if port.contains(':') => Err(format!(
            "`{host}:{port}`: an IPv6 host must be in brackets, e.g. udp://[::1]:4444"
        )),
        Some((host, port)) => Ok((host, Some(port))),
        None => Ok((authority, None)),
    }
}

fn parse_port(text: &str, what: &str) -> Result<u16, String> {
    match text.parse::<u16>() {
        Ok(0) => Err(format!("{what} 0 is not a port the robot can listen on")),
        Ok(port) => Ok(port),
        Err(_) => Err(format!("{what} `{text}` is not a number from 1 to 65535")),
    }
}

fn resolve(host: &str, port: u16) -> Result<SocketAddr, String> {
    let mut addresses = (host, port)
        .to_socket_addrs()
        .map_err(|e| format!("cannot resolve host `{host}`: {e}"))?;
    addresses
        .next()
        .ok_or_else(|| format!("host `{host}` resolves to no address"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::net::{IpAddr, Ipv4Addr, Ipv6Addr};

    const LOCAL: IpAddr = IpAddr::V4(Ipv4Addr::LOCALHOST);

    #[test]
    fn the_three_forms() {
        assert_eq!(
            RobotAddress::parse("udp://127.0.0.1"),
            Ok(RobotAddress::Split {
                sensors: SocketAddr::new(LOCAL, 4444),
                control: SocketAddr::new(LOCAL, 4445),
            })
        );
        assert_eq!(
            RobotAddress::parse("udp://127.0.0.1:5000"),
            Ok(RobotAddress::Single(SocketAddr::new(LOCAL, 5000)))
        );
        let split = RobotAddress::parse("udp://127.0.0.1:6000?control_port=6001").expect("valid");
        assert_eq!(split.sensors(), SocketAddr::new(LOCAL, 6000));
        assert_eq!(split.control(), SocketAddr::new(LOCAL, 6001));
        assert_eq!(
            RobotAddress::parse(&split.to_string()),
            Ok(split),
            "Display parses back"
        );
        assert_eq!(
            RobotAddress::parse("udp://[::1]:7000/"),
            Ok(RobotAddress::Single(SocketAddr::new(
                IpAddr::V6(Ipv6Addr::LOCALHOST),
                7000
            )))
        );
        let named = RobotAddress::parse("udp://localhost:7001").expect("localhost resolves");
        assert!(named.sensors().ip().is_loopback());
    }

    #[test]
    fn errors_name_the_address_and_the_problem() {
        let problem = |text: &str| match RobotAddress::parse(text) {
            Err(e) => {
                assert_eq!(e.address, text);
                assert!(e.to_string().contains(text), "{e}");
                e.problem
            }
            Ok(a) => panic!("{text} parsed as {a:?}"),
        };
        assert!(problem("127.0.0.1:4444").contains("udp://"));
        assert!(problem("tcp://127.0.0.1:4444").contains("udp://"));
        assert_eq!(problem("udp://:4444"), "no host");
        assert!(problem("udp://127.0.0.1:port").contains("`port` is not a number"));
        assert!(problem("udp://127.0.0.1:70000").contains("`70000`"));
        assert!(problem("udp://127.0.0.1:0").contains("port 0"));
        assert!(problem("udp://127.0.0.1:1?control_port=x").contains("control_port `x`"));
        assert!(problem("udp://127.0.0.1:1?speed=3").contains("unknown option `speed=3`"));
        assert!(problem("udp://::1:4444").contains("brackets"));
        assert!(problem("udp://[::1").contains("`]`"));
        assert!(problem("udp://no-such-host.invalid:4444").contains("cannot resolve"));
    }
}
