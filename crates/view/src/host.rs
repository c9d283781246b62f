//! The `Host` header check: the defence against DNS rebinding.
//!
//! A web page on another site can make the engineer's browser resolve a
//! name of its own (`evil.example`) to 127.0.0.1 and then read the view as
//! if it were that site: the browser's same-origin rule compares names, not
//! addresses. Every such request carries the attacker's name in its `Host`
//! header, so the view answers only requests whose `Host` is
//!
//! - an IP address literal (`127.0.0.1:8080`, `[::1]:8080`, `10.0.0.5`):
//!   a rebinding attack needs a name it controls, never a literal;
//! - `localhost` (or a name under `.localhost`, which resolvers keep on
//!   loopback, RFC 6761 section 6.3);
//! - this machine's host name, as `gethostname` gives it;
//! - a name the operator allowed (`touchdown view --allow-host NAME`), for
//!   a view reached through a DNS name of the rig's network.
//!
//! A request without a `Host` header is refused too (HTTP/1.1 requires one):
//! where convenience and protection disagree, the view refuses.

use std::net::IpAddr;

/// The names (besides IP literals and `localhost`) a request may give as
/// its `Host`, compared without case.
#[derive(Debug, Clone, Default)]
pub struct AllowedHosts {
    names: Vec<String>,
}

impl AllowedHosts {
    /// This machine's host name and the names given (each without a port).
    pub fn new(extra: &[String]) -> Self {
        let mut names: Vec<String> = extra.iter().map(|n| n.to_ascii_lowercase()).collect();
        if let Some(own) = machine_host_name() {
            names.push(own.to_ascii_lowercase());
        }
        AllowedHosts { names }
    }

    /// Whether a request whose `Host` header is `header` is answered.
    pub fn allows(&self, header: &str) -> bool {
        let Some(host) = host_part(header.trim()) else {
            return false;
        };
        if host.is_empty() {
            return false;
        }
        if host.parse::<IpAddr>().is_ok() {
            return true;
        }
        let host = host.trim_end_matches('.').to_ascii_lowercase();
        host == "localhost" || host.ends_with(".localhost") || self.names.contains(&host)
    }
}

/// The host of a `Host` header without its port: `[::1]:80` -> `::1`,
/// `name:80` -> `name`; `None` when it is not of that form.
fn host_part(header: &str) -> Option<&str> {
    if let Some(rest) = header.strip_prefix('[') {
        let (inside, after) = rest.split_once(']')?;
        return (after.is_empty() || port_ok(after.strip_prefix(':')?)).then_some(inside);
    }
    match header.rsplit_once(':') {
        // More than one colon outside brackets is not a host (an IPv6
        // literal must be bracketed).
        Some((name, _)) if name.contains(':') => None,
        Some((name, port)) => port_ok(port).then_some(name),
        None => Some(header),
    }
}

fn port_ok(port: &str) -> bool {
    port.parse::<u16>().is_ok()
}

/// This machine's host name (`gethostname(2)`), if it has a valid one.
fn machine_host_name() -> Option<String> {
    let mut buf = [0u8; 256];
    // SAFETY: the buffer is writable for its whole length, and the name is
    // read only up to the first NUL inside it.
    let rc = unsafe { libc::gethostname(buf.as_mut_ptr().cast(), buf.len()) };
    if rc != 0 {
        return None;
    }
    let end = buf.iter().position(|&b| b == 0)?;
    let name = std::str::from_utf8(&buf[..end]).ok()?;
    (!name.is_empty()).then(|| name.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn allowed() -> AllowedHosts {
        AllowedHosts {
            names: vec!["rig-view.plant.local".into()],
        }
    }

    #[test]
    fn literals_and_localhost_pass() {
        let a = allowed();
        for h in [
            "127.0.0.1:8080",
            "127.0.0.1",
            "[::1]:8080",
            "[::1]",
            "10.1.2.3:80",
            "localhost:8080",
            "LOCALHOST",
            "view.localhost:1",
            "localhost.",
            "rig-view.plant.local:8080",
            "Rig-View.Plant.Local",
        ] {
            assert!(a.allows(h), "{h} refused");
        }
    }

    #[test]
    fn other_names_and_malformed_headers_are_refused() {
        let a = allowed();
        for h in [
            "evil.example",
            "evil.example:8080",
            "localhost.evil.example",
            "127.0.0.1.nip.io:8080",
            "",
            ":8080",
            "::1",
            "[::1",
            "[::1]x",
            "localhost:99999",
            "localhost:http",
            "rig-view.plant.local.evil.example",
        ] {
            assert!(!a.allows(h), "{h:?} allowed");
        }
    }
}
