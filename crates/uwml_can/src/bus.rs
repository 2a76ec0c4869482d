//! Bus URIs and [`open`]: the backend a URI names. The trait, its errors and the counters are
//! uwml_can_core's, re-exported here.

pub use uwml_can_core::bus::{BusError, BusErrorKind, BusStats, CanBus};

#[cfg(test)]
use crate::Frame;

/// A parsed bus URI (docs/api.md).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum BusUri {
    /// `socketcan://IFACE`: a Linux SocketCAN interface.
    SocketCan {
        /// Interface name, e.g. `can0`.
        iface: String,
    },
    /// `socketcand://HOST:PORT/CHANNEL`: a socketcand server (or `uwml vcan`).
    Socketcand {
        /// Host name or address (IPv6 in brackets).
        host: String,
        /// TCP port.
        port: u16,
        /// Channel (bus) name on the server, e.g. `vcan0`.
        channel: String,
    },
    /// `socketcand:///PATH/CHANNEL`: the socketcand protocol over the Unix-domain socket
    /// `/PATH` of a `uwml vcan --unix /PATH` hub (empty host, as in `file:///`).
    SocketcandUnix {
        /// Absolute path of the socket.
        path: String,
        /// Channel (bus) name on the server, e.g. `vcan0`.
        channel: String,
    },
    /// `mem://NAME`: the in-process bus `NAME`.
    Mem {
        /// Bus name, shared by all handles of the process opened with it.
        name: String,
    },
}

fn valid_name(s: &str) -> bool {
    // socketcand channel names travel inside `< open NAME >`: no spaces, no angle brackets.
    !s.is_empty()
        && s.len() <= 64
        && s.bytes()
            .all(|b| b.is_ascii_graphic() && b != b'<' && b != b'>')
}

impl BusUri {
    /// Parse `socketcan://IFACE`, `socketcand://HOST:PORT/CHANNEL` or `mem://NAME`.
    pub fn parse(uri: &str) -> Result<BusUri, BusError> {
        let bad = |why: String| BusError::InvalidUri(format!("{uri:?}: {why}"));
        let (scheme, rest) = uri.split_once("://").ok_or_else(|| {
            bad("expected socketcan://IFACE, socketcand://HOST:PORT/CHANNEL or mem://NAME".into())
        })?;
        match scheme {
            "socketcan" => {
                if rest.is_empty() || rest.len() > 15 || !valid_name(rest) || rest.contains('/') {
                    return Err(bad(
                        "interface name must be 1–15 printable characters without '/'".into(),
                    ));
                }
                Ok(BusUri::SocketCan {
                    iface: rest.to_string(),
                })
            }
            "mem" => {
                if !valid_name(rest) {
                    return Err(bad("bus name must be 1–64 printable characters".into()));
                }
                Ok(BusUri::Mem {
                    name: rest.to_string(),
                })
            }
            "socketcand" if rest.starts_with('/') => {
                let (path, channel) = rest
                    .rsplit_once('/')
                    .filter(|(p, _)| p.len() > 1)
                    .ok_or_else(|| {
                        bad("expected socketcand:///PATH/CHANNEL (socket path missing)".into())
                    })?;
                if !valid_name(channel) {
                    return Err(bad("channel must be 1–64 printable characters".into()));
                }
                // sun_path holds 108 bytes including the terminating NUL.
                if path.len() > 107 || path.contains('\0') {
                    return Err(bad(format!(
                        "socket path of {} bytes: allowed 2–107 bytes without NUL",
                        path.len()
                    )));
                }
                Ok(BusUri::SocketcandUnix {
                    path: path.to_string(),
                    channel: channel.to_string(),
                })
            }
            "socketcand" => {
                let (hostport, channel) = rest.split_once('/').ok_or_else(|| {
                    bad("expected socketcand://HOST:PORT/CHANNEL (channel missing)".into())
                })?;
                if !valid_name(channel) || channel.contains('/') {
                    return Err(bad(
                        "channel must be 1–64 printable characters without '/'".into()
                    ));
                }
                let (host, port) = if let Some(h) = hostport.strip_prefix('[') {
                    let (h, p) = h
                        .split_once("]:")
                        .ok_or_else(|| bad("expected [IPv6]:PORT".into()))?;
                    (h, p)
                } else {
                    hostport
                        .rsplit_once(':')
                        .ok_or_else(|| bad("expected HOST:PORT (port missing)".into()))?
                };
                if host.is_empty() {
                    return Err(bad("host missing".into()));
                }
                let port: u16 = port
                    .parse()
                    .ok()
                    .filter(|p| *p != 0)
                    .ok_or_else(|| bad(format!("port {port:?}: allowed 1–65535")))?;
                Ok(BusUri::Socketcand {
                    host: host.to_string(),
                    port,
                    channel: channel.to_string(),
                })
            }
            other => Err(bad(format!(
                "unknown scheme {other:?}; allowed socketcan, socketcand, mem"
            ))),
        }
    }
}

/// Open the bus named by `uri` (docs/api.md): `socketcan://IFACE`, `socketcand://HOST:PORT/CHANNEL`
/// or `mem://NAME`; also `socketcand:///PATH/CHANNEL` (a `uwml vcan --unix PATH` hub).
pub fn open(uri: &str) -> Result<Box<dyn CanBus + Send>, BusError> {
    match BusUri::parse(uri)? {
        BusUri::Mem { name } => Ok(Box::new(crate::mem::MemBus::open(&name))),
        BusUri::Socketcand {
            host,
            port,
            channel,
        } => Ok(Box::new(crate::socketcand_client::SocketcandBus::connect(
            &host, port, &channel, uri,
        )?)),
        BusUri::SocketcandUnix { path, channel } => Ok(Box::new(
            crate::socketcand_client::SocketcandBus::connect_unix(&path, &channel, uri)?,
        )),
        BusUri::SocketCan { iface } => Ok(Box::new(crate::socketcan_bus::SocketCanBus::open(
            &iface, uri,
        )?)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn open_selects_the_backend_and_boxes_are_buses() {
        fn generic<B: CanBus>(mut b: B) -> String {
            b.send(&Frame::new(0x100, &[1]).unwrap()).unwrap();
            b.uri().to_string()
        }
        let mut rx = open("mem://bus-open-test").unwrap();
        let tx = open("mem://bus-open-test").unwrap();
        assert_eq!(generic(tx), "mem://bus-open-test");
        assert_eq!(rx.try_recv().unwrap().unwrap().payload(), &[1]);
        assert_eq!(
            rx.now_us(),
            0,
            "mem:// keeps its virtual clock through the box"
        );
        let e = open("socketcan://nonexistent0").err().unwrap();
        assert_eq!(e.kind(), BusErrorKind::Io, "{e}");
        assert!(e.to_string().contains("socketcan://nonexistent0"), "{e}");
    }

    #[test]
    fn uri_parsing() {
        assert_eq!(
            BusUri::parse("mem://leg").unwrap(),
            BusUri::Mem { name: "leg".into() }
        );
        assert_eq!(
            BusUri::parse("socketcan://can0").unwrap(),
            BusUri::SocketCan {
                iface: "can0".into()
            }
        );
        assert_eq!(
            BusUri::parse("socketcand://127.0.0.1:29536/vcan0").unwrap(),
            BusUri::Socketcand {
                host: "127.0.0.1".into(),
                port: 29536,
                channel: "vcan0".into()
            }
        );
        assert_eq!(
            BusUri::parse("socketcand://[::1]:29536/can0").unwrap(),
            BusUri::Socketcand {
                host: "::1".into(),
                port: 29536,
                channel: "can0".into()
            }
        );
        assert_eq!(
            BusUri::parse("socketcand:///tmp/uwml-vcan.sock/vcan0").unwrap(),
            BusUri::SocketcandUnix {
                path: "/tmp/uwml-vcan.sock".into(),
                channel: "vcan0".into()
            }
        );
        let long = format!("socketcand:///{}/vcan0", "x".repeat(107));
        for bad in [
            "socketcand:///vcan0",
            "socketcand:///tmp/s.sock/",
            "socketcand:///tmp/s.sock/a b",
            long.as_str(),
            "",
            "mem://",
            "mem://a b",
            "tcp://x",
            "socketcand://127.0.0.1/vcan0",
            "socketcand://127.0.0.1:0/vcan0",
            "socketcand://127.0.0.1:70000/vcan0",
            "socketcand://127.0.0.1:1234",
            "socketcand://:1234/x",
            "socketcan://",
            "socketcan://a/b",
            "socketcan://waytoolonginterfacename",
        ] {
            let e = BusUri::parse(bad).unwrap_err();
            assert_eq!(e.kind(), BusErrorKind::InvalidUri, "{bad}");
            assert!(e.to_string().contains("bus URI"), "{e}");
        }
    }
}
