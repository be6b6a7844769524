//! HTTP/1.1 for `glide serve`: one request per connection, read within bounds of size (head, header
//! count, body) and time, and answered with `Connection: close`.

use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

/// The longest request head (request line and headers) read; a longer one is answered 431.
pub(super) const MAX_HEAD: usize = 16 * 1024;
/// The most header lines a request may have.
pub(super) const MAX_HEADERS: usize = 100;
/// The largest request body read; a larger `Content-Length` is answered 413 without reading it.
pub(super) const MAX_BODY: usize = 1 << 20;
/// The time a client has, from its connection, to send its whole request.
pub(super) const REQUEST_TIME: Duration = Duration::from_secs(10);
/// The time a client has to take each part of a response before the connection is dropped.
pub(super) const WRITE_TIME: Duration = Duration::from_secs(30);

/// One request as read.
pub(super) struct Request {
    /// `GET`, `POST`, ...
    pub method: String,
    /// The percent-decoded path, without the query.
    pub path: String,
    /// The percent-decoded query parameters.
    pub query: BTreeMap<String, String>,
    /// Header names in lower case, with their values trimmed.
    pub headers: Vec<(String, String)>,
    /// The body (at most [`MAX_BODY`] bytes).
    pub body: Vec<u8>,
}

impl Request {
    /// The value of a header (the first, if it is given more than once).
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }
}

/// Why no request came: the client went away or sent nothing (no answer is owed), or an answer saying why.
pub(super) enum NoRequest {
    /// The connection closed, was dropped by the server, or idled out before a byte came.
    Gone,
    /// An answer to send: status line text and the reason.
    Refused(&'static str, String),
}

fn refused(status: &'static str, why: impl Into<String>) -> NoRequest {
    NoRequest::Refused(status, why.into())
}

/// Reads one request from `stream`: the head up to [`MAX_HEAD`] bytes, then the body its
/// `Content-Length` gives, everything by `deadline`.
pub(super) fn read_request(stream: &TcpStream, deadline: Instant) -> Result<Request, NoRequest> {
    let mut buf: Vec<u8> = Vec::with_capacity(1024);
    let head_end = loop {
        if let Some(end) = head_end(&buf) {
            break end;
        }
        if buf.len() >= MAX_HEAD {
            return Err(refused(
                "431 Request Header Fields Too Large",
                format!("the request head is longer than {MAX_HEAD} bytes"),
            ));
        }
        let room = MAX_HEAD + 4 - buf.len();
        match read_some(stream, &mut buf, room.min(4096), deadline) {
            Ok(0) => return Err(NoRequest::Gone),
            Ok(_) => {}
            Err(e) if is_timeout(&e) && !buf.is_empty() => {
                return Err(refused(
                    "408 Request Timeout",
                    format!("the request did not arrive within {REQUEST_TIME:?}"),
                ));
            }
            Err(_) => return Err(NoRequest::Gone),
        }
    };
    let head = std::str::from_utf8(&buf[..head_end.0])
        .map_err(|_| refused("400 Bad Request", "the request head is not UTF-8"))?;
    let mut lines = head.split('\n').map(|l| l.trim_end_matches('\r'));
    let (method, target) = request_line(lines.next().unwrap_or(""))?;
    let headers = header_lines(lines)?;
    let mut req = Request {
        method,
        path: String::new(),
        query: BTreeMap::new(),
        headers,
        body: Vec::new(),
    };
    let length = body_length(&req)?;
    let mut body = buf.split_off(head_end.1);
    body.truncate(length);
    while body.len() < length {
        let want = length - body.len();
        match read_some(stream, &mut body, want, deadline) {
            Ok(0) => return Err(NoRequest::Gone),
            Ok(_) => {}
            Err(e) if is_timeout(&e) => {
                return Err(refused(
                    "408 Request Timeout",
                    format!("the request body did not arrive within {REQUEST_TIME:?}"),
                ));
            }
            Err(_) => return Err(NoRequest::Gone),
        }
    }
    req.body = body;
    let (path, q) = target.split_once('?').unwrap_or((&target, ""));
    req.path = decode(path);
    req.query = q
        .split('&')
        .filter_map(|kv| kv.split_once('='))
        .map(|(k, v)| (decode(k), decode(v)))
        .collect();
    Ok(req)
}

/// Where the head ends in `buf` (the end of its text, the start of the body), if it has ended.
fn head_end(buf: &[u8]) -> Option<(usize, usize)> {
    let crlf = buf.windows(4).position(|w| w == b"\r\n\r\n");
    let lf = buf.windows(2).position(|w| w == b"\n\n");
    match (crlf, lf) {
        (Some(a), Some(b)) if b + 1 < a => Some((b, b + 2)),
        (Some(a), _) => Some((a, a + 4)),
        (None, Some(b)) => Some((b, b + 2)),
        (None, None) => None,
    }
}

/// Reads up to `max` more bytes onto `buf`, waiting no later than `deadline`.
fn read_some(
    mut stream: &TcpStream,
    buf: &mut Vec<u8>,
    max: usize,
    deadline: Instant,
) -> std::io::Result<usize> {
    let left = deadline.saturating_duration_since(Instant::now());
    if left.is_zero() {
        return Err(std::io::ErrorKind::TimedOut.into());
    }
    stream.set_read_timeout(Some(left))?;
    let mut chunk = [0u8; 4096];
    let n = stream.read(&mut chunk[..max.min(4096)])?;
    buf.extend_from_slice(&chunk[..n]);
    Ok(n)
}

fn is_timeout(e: &std::io::Error) -> bool {
    matches!(
        e.kind(),
        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
    )
}

/// The method and target of a request line `METHOD /target HTTP/1.x`.
fn request_line(line: &str) -> Result<(String, String), NoRequest> {
    let parts: Vec<&str> = line.split(' ').collect();
    match parts.as_slice() {
        [m, t, v]
            if !m.is_empty()
                && m.bytes().all(|b| b.is_ascii_uppercase())
                && t.starts_with('/')
                && matches!(*v, "HTTP/1.0" | "HTTP/1.1") =>
        {
            Ok((m.to_string(), t.to_string()))
        }
        _ => Err(refused(
            "400 Bad Request",
            "the request line must be `METHOD /path HTTP/1.1`",
        )),
    }
}

/// The header lines as lower-case names and trimmed values, at most [`MAX_HEADERS`].
fn header_lines<'a>(
    lines: impl Iterator<Item = &'a str>,
) -> Result<Vec<(String, String)>, NoRequest> {
    let mut headers = Vec::new();
    for l in lines {
        if headers.len() == MAX_HEADERS {
            return Err(refused(
                "431 Request Header Fields Too Large",
                format!("more than {MAX_HEADERS} header lines"),
            ));
        }
        let Some((k, v)) = l.split_once(':') else {
            return Err(refused(
                "400 Bad Request",
                "a header line must be `Name: value`",
            ));
        };
        headers.push((k.trim().to_ascii_lowercase(), v.trim().to_string()));
    }
    Ok(headers)
}

/// The body length a request declares: its one `Content-Length` (no chunked bodies), at most [`MAX_BODY`].
fn body_length(req: &Request) -> Result<usize, NoRequest> {
    if req.header("transfer-encoding").is_some() {
        return Err(refused(
            "501 Not Implemented",
            "chunked request bodies are not accepted; send Content-Length",
        ));
    }
    let mut lengths = req
        .headers
        .iter()
        .filter(|(k, _)| k == "content-length")
        .map(|(_, v)| v);
    let Some(first) = lengths.next() else {
        return Ok(0);
    };
    if lengths.any(|v| v != first) {
        return Err(refused(
            "400 Bad Request",
            "Content-Length is given twice with different values",
        ));
    }
    let n: u64 = first
        .parse()
        .map_err(|_| refused("400 Bad Request", "Content-Length must be a number"))?;
    if n > MAX_BODY as u64 {
        return Err(refused(
            "413 Content Too Large",
            format!("the request body may be at most {MAX_BODY} bytes"),
        ));
    }
    Ok(n as usize)
}

/// Percent-decoding (and `+` as space) of a URL component.
pub(super) fn decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'+' => out.push(b' '),
            b'%' if i + 2 < b.len() => {
                match std::str::from_utf8(&b[i + 1..i + 3])
                    .ok()
                    .and_then(|h| u8::from_str_radix(h, 16).ok())
                {
                    Some(v) => {
                        out.push(v);
                        i += 2;
                    }
                    None => out.push(b'%'),
                }
            }
            c => out.push(c),
        }
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Writes one whole response and flushes it; the client has [`WRITE_TIME`] for each write.
pub(super) fn respond(
    mut stream: &TcpStream,
    status: &str,
    ctype: &str,
    extra: &[(&str, &str)],
    body: &[u8],
) -> std::io::Result<()> {
    stream.set_write_timeout(Some(WRITE_TIME))?;
    let mut head = format!(
        "HTTP/1.1 {status}\r\nContent-Type: {ctype}\r\nContent-Length: {}\r\nCache-Control: no-store\r\n\
         X-Content-Type-Options: nosniff\r\nX-Frame-Options: DENY\r\nReferrer-Policy: no-referrer\r\nConnection: close\r\n",
        body.len()
    );
    for (k, v) in extra {
        head.push_str(&format!("{k}: {v}\r\n"));
    }
    head.push_str("\r\n");
    stream.write_all(head.as_bytes())?;
    stream.write_all(body)?;
    stream.flush()
}

/// A JSON answer with a status.
pub(super) fn respond_json(
    stream: &TcpStream,
    status: &str,
    extra: &[(&str, &str)],
    v: &serde_json::Value,
) -> std::io::Result<()> {
    respond(
        stream,
        status,
        "application/json",
        extra,
        v.to_string().as_bytes(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_head_ends_at_the_first_blank_line_of_either_kind() {
        // 14 bytes of request line + CRLF, 7 of header: the blank line's CRLF CRLF starts at 23.
        assert_eq!(
            head_end(b"GET / HTTP/1.1\r\nHost: a\r\n\r\nbody"),
            Some((23, 27))
        );
        assert_eq!(head_end(b"GET / HTTP/1.1\nHost: a\n\nbody"), Some((22, 24)));
        assert_eq!(head_end(b"GET / HTTP/1.1\r\nHost: a\r\n"), None);
    }

    #[test]
    fn request_lines_must_have_a_method_a_path_and_a_version() {
        assert!(request_line("GET /api/robot HTTP/1.1").is_ok());
        for bad in [
            "GET",
            "get / HTTP/1.1",
            "GET x HTTP/1.1",
            "GET / HTTP/2",
            "GET  / HTTP/1.1",
        ] {
            assert!(request_line(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn percent_decoding() {
        assert_eq!(decode("a%20b+c%2F"), "a b c/");
        assert_eq!(decode("%zz%"), "%zz%");
    }
}
