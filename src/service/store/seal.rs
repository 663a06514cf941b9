//! The seal on every stored value: a tag over the value's full key and its bytes, checked before
//! anything else reads it.
//!
//! With a secret (`--store-secret`, shared by the replicas of one deployment) the tag is
//! HMAC-SHA-256: a value that a process without the secret wrote, or that was moved to another key,
//! is refused. Without one it is plain SHA-256, which catches corruption and values moved between
//! keys, not a writer who recomputes it; the contents are then verified on their own (a scenario
//! by its id, a gain by the independent check), so such a writer can cost time and rates, never a
//! certificate.
//!
//! Layout: `st1:` + 64 hex digits + `\n` + the body.

use hmac::{Hmac, Mac};
use sha2::{Digest, Sha256};

const MAGIC: &[u8] = b"st1:";
const TAG_HEX: usize = 64;

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn unhex(text: &[u8]) -> Option<Vec<u8>> {
    let digit = |c: u8| (c as char).to_digit(16).map(|d| d as u8);
    text.chunks(2)
        .map(|p| match p {
            [a, b] => Some(digit(*a)? << 4 | digit(*b)?),
            _ => None,
        })
        .collect()
}

fn mac(secret: &[u8]) -> Hmac<Sha256> {
    // HMAC takes keys of any length (longer ones are hashed first)
    <Hmac<Sha256> as Mac>::new_from_slice(secret).unwrap_or_else(|_| unreachable!())
}

fn plain_tag(key: &str, body: &[u8]) -> [u8; 32] {
    let mut h = Sha256::new();
    h.update(key.as_bytes());
    h.update([0]);
    h.update(body);
    h.finalize().into()
}

/// `body` sealed for `key`.
pub fn seal(secret: Option<&[u8]>, key: &str, body: &[u8]) -> Vec<u8> {
    let tag: Vec<u8> = match secret {
        Some(s) => {
            let mut m = mac(s);
            m.update(key.as_bytes());
            m.update(&[0]);
            m.update(body);
            m.finalize().into_bytes().to_vec()
        }
        None => plain_tag(key, body).to_vec(),
    };
    let mut out = Vec::with_capacity(MAGIC.len() + TAG_HEX + 1 + body.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(hex(&tag).as_bytes());
    out.push(b'\n');
    out.extend_from_slice(body);
    out
}

/// The body of `value` when its seal is intact for `key`, else `None`.
pub fn open<'v>(secret: Option<&[u8]>, key: &str, value: &'v [u8]) -> Option<&'v [u8]> {
    let rest = value.strip_prefix(MAGIC)?;
    if rest.len() < TAG_HEX + 1 || rest[TAG_HEX] != b'\n' {
        return None;
    }
    let tag = unhex(&rest[..TAG_HEX])?;
    let body = &rest[TAG_HEX + 1..];
    let intact = match secret {
        Some(s) => {
            let mut m = mac(s);
            m.update(key.as_bytes());
            m.update(&[0]);
            m.update(body);
            // constant time
            m.verify_slice(&tag).is_ok()
        }
        None => tag == plain_tag(key, body),
    };
    intact.then_some(body)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sealed_value_opens_only_under_its_key_and_secret() {
        for secret in [None, Some(&b"s3cret"[..])] {
            let v = seal(secret, "k1", b"{\"a\":1}");
            assert_eq!(open(secret, "k1", &v), Some(&b"{\"a\":1}"[..]));
            assert_eq!(open(secret, "k2", &v), None, "moved to another key");
            let mut flipped = v.clone();
            let last = flipped.len() - 1;
            flipped[last] ^= 1;
            assert_eq!(open(secret, "k1", &flipped), None, "a changed byte");
            assert_eq!(open(secret, "k1", b"{\"a\":1}"), None, "no seal");
            assert_eq!(open(secret, "k1", b"st1:zz\n"), None, "a short tag");
        }
        let with_secret = seal(Some(b"one"), "k", b"x");
        assert_eq!(open(Some(b"two"), "k", &with_secret), None);
        // a value sealed without the secret (by a writer who does not know it) is refused
        assert_eq!(open(Some(b"one"), "k", &seal(None, "k", b"x")), None);
    }
}
