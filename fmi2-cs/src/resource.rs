//! Resource location: the `fmuResourceLocation` URI (file:// and percent-encoding) as a path.

use crate::*;
use std::path::PathBuf;

/// The directory named by `fmuResourceLocation`: `file:///abs`, `file:/abs` or
/// `file://localhost/abs`, percent-encoded (RFC 3986 / RFC 8089).
pub fn resource_directory(uri: &str) -> Result<PathBuf, String> {
    let path = if let Some(rest) = uri.strip_prefix("file://") {
        if rest.starts_with('/') {
            rest
        } else if let Some(after_host) = rest.strip_prefix("localhost") {
            if !after_host.starts_with('/') {
                return Err(format!(
                    "resource location {uri:?}: expected a path after file://localhost"
                ));
            }
            after_host
        } else {
            return Err(format!(
                "resource location {uri:?}: only local files (no host or localhost) are supported"
            ));
        }
    } else if let Some(rest) = uri.strip_prefix("file:") {
        if !rest.starts_with('/') {
            return Err(format!(
                "resource location {uri:?} is not an absolute file: URI"
            ));
        }
        rest
    } else {
        return Err(format!("resource location {uri:?} is not a file: URI"));
    };
    let bytes = percent_decode(path).map_err(|e| format!("resource location {uri:?}: {e}"))?;
    use std::os::unix::ffi::OsStringExt;
    Ok(PathBuf::from(std::ffi::OsString::from_vec(bytes)))
}

/// Decodes the percent escapes of `s`. A '%' not followed by two hex digits is an error: the
/// decoder of `percent-encoding` would pass it through, and a wrong path is worse than a refusal.
pub(crate) fn percent_decode(s: &str) -> Result<Vec<u8>, String> {
    let b = s.as_bytes();
    if let Some(i) = (0..b.len()).find(|&i| {
        b[i] == b'%'
            && !b
                .get(i + 1..i + 3)
                .is_some_and(|h| h.iter().all(u8::is_ascii_hexdigit))
    }) {
        return Err(format!("invalid percent escape at byte {i}"));
    }
    Ok(percent_encoding::percent_decode_str(s).collect())
}

pub(crate) unsafe fn c_str<'a>(p: fmi2String) -> Option<&'a str> {
    if p.is_null() {
        None
    } else {
        CStr::from_ptr(p).to_str().ok()
    }
}
