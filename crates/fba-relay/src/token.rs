//! Room access tokens: who may enter which room under which name, until when.
//!
//! A token is `1.<expiry>.<mac>`: version 1, the expiry in seconds since the Unix epoch, and
//! the lowercase hex HMAC-SHA256, under the server's secret, of
//! `"fba-relay-token-v1" ‖ u32 len(room) ‖ room ‖ u32 len(name) ‖ name ‖ u64 expiry`
//! (lengths and expiry big-endian). The lengths make the input unambiguous whatever the names
//! contain. Whoever holds the secret issues tokens (`fba token`); the relay only verifies them,
//! in constant time (docs/PROTOCOL.md *Tokens*).

use hmac::{Hmac, Mac};
use sha2::Sha256;

/// Shortest secret the relay accepts, in bytes.
pub const MIN_SECRET_BYTES: usize = 16;

/// Why a token was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum TokenError {
    /// No token was given.
    #[error("no access token")]
    Missing,
    /// Not of the form `1.<expiry>.<64 hex digits>`.
    #[error("malformed access token")]
    Malformed,
    /// The MAC does not match this room and name under this server's secret.
    #[error("access token not valid for this room and name")]
    Forged,
    /// Valid but expired.
    #[error("access token expired")]
    Expired,
}

fn mac(secret: &[u8], room: &str, name: &str, expiry: u64) -> Hmac<Sha256> {
    let mut m = <Hmac<Sha256> as Mac>::new_from_slice(secret).expect("HMAC takes any key length");
    m.update(b"fba-relay-token-v1");
    m.update(&(room.len() as u32).to_be_bytes());
    m.update(room.as_bytes());
    m.update(&(name.len() as u32).to_be_bytes());
    m.update(name.as_bytes());
    m.update(&expiry.to_be_bytes());
    m
}

/// Issues a token for `room` and `name`, valid until `expiry` (seconds since the Unix epoch).
pub fn issue(secret: &[u8], room: &str, name: &str, expiry: u64) -> String {
    let tag = mac(secret, room, name, expiry).finalize().into_bytes();
    let hex: String = tag.iter().map(|b| format!("{b:02x}")).collect();
    format!("1.{expiry}.{hex}")
}

/// Checks `token` for `room` and `name` at time `now` (seconds since the Unix epoch).
pub fn verify(
    secret: &[u8],
    token: &str,
    room: &str,
    name: &str,
    now: u64,
) -> Result<(), TokenError> {
    if token.is_empty() {
        return Err(TokenError::Missing);
    }
    let mut parts = token.split('.');
    let (Some("1"), Some(exp), Some(hex), None) =
        (parts.next(), parts.next(), parts.next(), parts.next())
    else {
        return Err(TokenError::Malformed);
    };
    if exp.is_empty() || exp.len() > 20 || !exp.bytes().all(|b| b.is_ascii_digit()) {
        return Err(TokenError::Malformed);
    }
    let expiry: u64 = exp.parse().map_err(|_| TokenError::Malformed)?;
    if hex.len() != 64 || !hex.bytes().all(|b| b.is_ascii_hexdigit()) {
        return Err(TokenError::Malformed);
    }
    let mut tag = [0u8; 32];
    for (i, t) in tag.iter_mut().enumerate() {
        *t = u8::from_str_radix(&hex[2 * i..2 * i + 2], 16).map_err(|_| TokenError::Malformed)?;
    }
    mac(secret, room, name, expiry)
        .verify_slice(&tag)
        .map_err(|_| TokenError::Forged)?;
    if now >= expiry {
        return Err(TokenError::Expired);
    }
    Ok(())
}

/// Seconds since the Unix epoch, now.
pub fn now_secs() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const S: &[u8] = b"0123456789abcdef-secret";

    #[test]
    fn issue_then_verify() {
        let t = issue(S, "lobby", "ann", 2000);
        assert_eq!(verify(S, &t, "lobby", "ann", 1999), Ok(()));
        assert_eq!(
            verify(S, &t, "lobby", "ann", 2000),
            Err(TokenError::Expired)
        );
        assert_eq!(verify(S, &t, "lobby", "bob", 1), Err(TokenError::Forged));
        assert_eq!(verify(S, &t, "other", "ann", 1), Err(TokenError::Forged));
        assert_eq!(
            verify(b"another secret!!", &t, "lobby", "ann", 1),
            Err(TokenError::Forged)
        );
        assert_eq!(verify(S, "", "lobby", "ann", 1), Err(TokenError::Missing));
        assert_eq!(
            verify(S, "1.2000", "lobby", "ann", 1),
            Err(TokenError::Malformed)
        );
        // A later expiry with the old MAC: forged, not extended.
        let forged = t.replacen("2000", "9000", 1);
        assert_eq!(
            verify(S, &forged, "lobby", "ann", 1),
            Err(TokenError::Forged)
        );
    }

    #[test]
    fn names_cannot_be_shifted_between_fields() {
        let t = issue(S, "ab", "c", 10);
        assert_eq!(verify(S, &t, "a", "bc", 1), Err(TokenError::Forged));
    }

    proptest! {
        #[test]
        fn any_string_is_refused_or_valid(s in ".{0,100}") {
            let r = verify(S, &s, "room", "name", 0);
            prop_assert!(r.is_err());
        }

        #[test]
        fn one_flipped_hex_digit_is_forged(pos in 0usize..64, room in "[a-z]{1,8}", name in "[a-z]{1,8}") {
            let t = issue(S, &room, &name, 100);
            let mut b = t.into_bytes();
            let at = b.len() - 64 + pos;
            b[at] = if b[at] == b'0' { b'1' } else { b'0' };
            let t = String::from_utf8(b).unwrap();
            prop_assert_eq!(verify(S, &t, &room, &name, 1), Err(TokenError::Forged));
        }
    }
}
