//! The HTTP/1.1 that `hari play` speaks: one request per connection, read with hard limits on
//! size and time, answered with `Connection: close`.
//!
//! std only, so that every limit is this file's: the head (request line and headers) is at
//! most [`HEAD_LIMIT`] bytes; a body is at most [`BODY_LIMIT`] bytes, read through
//! `Read::take` (413 when over, up front when its `Content-Length` says so); reading one
//! request may take at most [`DEADLINE`] (408 after that). Nothing after the one request is
//! read, except a bounded drain before the socket closes so that the client sees the answer.
//! (tiny_http, used before, read whatever body was announced when a request was dropped, into
//! one buffer of the announced size: one request claiming a terabyte aborted the server.)

use std::io::{ErrorKind, Read, Write};
use std::net::{Shutdown, TcpStream};
use std::time::{Duration, Instant};

use super::ErrorCode;

/// The most bytes of request line and headers read.
pub const HEAD_LIMIT: usize = 16 * 1024;
/// The largest request body accepted (64 KiB).
pub const BODY_LIMIT: usize = 64 * 1024;
/// The most headers accepted.
pub const HEADER_COUNT_LIMIT: usize = 100;
/// The longest one request may take to arrive, head and body.
pub const DEADLINE: Duration = Duration::from_secs(5);

/// A request's method, target and headers, and the body bytes that came with them.
#[derive(Debug)]
pub struct Head {
    pub method: String,
    /// The request target as sent (origin form: `/path?query`).
    pub target: String,
    pub headers: Vec<(String, String)>,
    /// Bytes after the head that arrived in the same reads (the start of the body).
    rest: Vec<u8>,
}

impl Head {
    /// The target's path (without the query).
    pub fn path(&self) -> &str {
        self.target.split('?').next().unwrap_or("")
    }

    /// Every value of header `name` (case-insensitive), in order.
    pub fn all<'a>(&'a self, name: &'a str) -> impl Iterator<Item = &'a str> + 'a {
        self.headers
            .iter()
            .filter(move |(n, _)| n.eq_ignore_ascii_case(name))
            .map(|(_, v)| v.as_str())
    }

    /// The first value of header `name`.
    pub fn get(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(n, _)| n.eq_ignore_ascii_case(name))
            .map(|(_, v)| v.as_str())
    }
}

/// Why a request is not handled.
#[derive(Debug)]
pub enum Failure {
    /// Answer with this error (and its status) and message.
    Refuse(ErrorCode, String),
    /// The client went away: nobody to answer.
    Gone,
}

fn refuse(code: ErrorCode, msg: impl Into<String>) -> Failure {
    Failure::Refuse(code, msg.into())
}

/// Reads once into `buf`, waiting at most until `deadline`.
fn read_by(stream: &mut TcpStream, buf: &mut [u8], deadline: Instant) -> Result<usize, Failure> {
    let left = deadline.saturating_duration_since(Instant::now());
    if left.is_zero() {
        return Err(timed_out());
    }
    stream
        .set_read_timeout(Some(left))
        .map_err(|_| Failure::Gone)?;
    loop {
        match stream.read(buf) {
            Ok(n) => return Ok(n),
            Err(e) if e.kind() == ErrorKind::Interrupted => continue,
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                return Err(timed_out());
            }
            Err(_) => return Err(Failure::Gone),
        }
    }
}

fn timed_out() -> Failure {
    refuse(
        ErrorCode::Timeout,
        format!("the request did not arrive within {} s", DEADLINE.as_secs()),
    )
}

fn head_end(buf: &[u8]) -> Option<(usize, usize)> {
    let crlf = buf
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .map(|k| (k, 4));
    let lf = buf.windows(2).position(|w| w == b"\n\n").map(|k| (k, 2));
    match (crlf, lf) {
        (Some(a), Some(b)) => Some(if a.0 <= b.0 { a } else { b }),
        (a, b) => a.or(b),
    }
}

/// RFC 9110 `tchar`.
fn is_token(s: &str) -> bool {
    !s.is_empty()
        && s.bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"!#$%&'*+-.^_`|~".contains(&b))
}

/// Reads and parses one request's head, by `deadline`.
pub fn read_head(stream: &mut TcpStream, deadline: Instant) -> Result<Head, Failure> {
    let (buf, end, sep) = read_head_bytes(stream, deadline)?;
    if end > HEAD_LIMIT {
        return Err(refuse(
            ErrorCode::HeadersTooLarge,
            format!("the request line and headers exceed {HEAD_LIMIT} bytes"),
        ));
    }
    let rest = buf[end + sep..].to_vec();
    let text = std::str::from_utf8(&buf[..end]).map_err(|_| {
        refuse(
            ErrorCode::BadRequest,
            "the request line and headers are not UTF-8 text",
        )
    })?;
    // Blank lines before the request line are allowed (RFC 9112 2.2).
    let mut lines = text
        .split('\n')
        .map(|l| l.strip_suffix('\r').unwrap_or(l))
        .skip_while(|l| l.is_empty());
    let (method, target) = request_line(lines.next().unwrap_or(""))?;
    let headers = header_fields(lines)?;
    Ok(Head {
        method: method.to_string(),
        target: target.to_string(),
        headers,
        rest,
    })
}

/// Reads until the head's end (a blank line) by `deadline`: returns what was read, where the
/// head ends and the length of the blank line's separator.
fn read_head_bytes(
    stream: &mut TcpStream,
    deadline: Instant,
) -> Result<(Vec<u8>, usize, usize), Failure> {
    let mut buf = Vec::with_capacity(4096);
    let mut chunk = [0u8; 4096];
    loop {
        if let Some(found) = head_end(&buf) {
            let (end, sep) = found;
            return Ok((buf, end, sep));
        }
        if buf.len() > HEAD_LIMIT {
            return Err(refuse(
                ErrorCode::HeadersTooLarge,
                format!("the request line and headers exceed {HEAD_LIMIT} bytes"),
            ));
        }
        let n = read_by(stream, &mut chunk, deadline)?;
        if n == 0 {
            return Err(if buf.iter().all(u8::is_ascii_whitespace) {
                Failure::Gone
            } else {
                refuse(
                    ErrorCode::BadRequest,
                    "the connection closed in the middle of the request",
                )
            });
        }
        buf.extend_from_slice(&chunk[..n]);
    }
}

/// The request line's method and target (`METHOD /path HTTP/1.1`).
fn request_line(line: &str) -> Result<(&str, &str), Failure> {
    let parts: Vec<&str> = line.split(' ').collect();
    let [method, target, version] = parts[..] else {
        return Err(refuse(
            ErrorCode::BadRequest,
            "malformed request line: expected METHOD /path HTTP/1.1",
        ));
    };
    if !is_token(method) || method.len() > 32 {
        return Err(refuse(ErrorCode::BadRequest, "malformed request method"));
    }
    if !target.starts_with('/') || target.bytes().any(|b| b <= b' ' || b == 0x7f) {
        return Err(refuse(
            ErrorCode::BadRequest,
            "malformed request target: expected a path starting with /",
        ));
    }
    if version != "HTTP/1.1" && version != "HTTP/1.0" {
        // (400, not 505: no request is answered with a server error)
        return Err(refuse(
            ErrorCode::BadRequest,
            "only HTTP/1.0 and HTTP/1.1 are spoken here",
        ));
    }
    Ok((method, target))
}

/// The header fields (`Name: value` lines), at most [`HEADER_COUNT_LIMIT`] of them.
fn header_fields<'a>(
    lines: impl Iterator<Item = &'a str>,
) -> Result<Vec<(String, String)>, Failure> {
    let mut headers = Vec::new();
    for l in lines {
        if l.starts_with([' ', '\t']) {
            return Err(refuse(
                ErrorCode::BadRequest,
                "folded header lines are not accepted",
            ));
        }
        let Some((name, value)) = l.split_once(':') else {
            return Err(refuse(
                ErrorCode::BadRequest,
                "malformed header line: expected Name: value",
            ));
        };
        let value = value.trim_matches([' ', '\t']);
        if !is_token(name) || value.chars().any(|c| c.is_control() && c != '\t') {
            return Err(refuse(
                ErrorCode::BadRequest,
                format!("malformed header {name:?}"),
            ));
        }
        if headers.len() == HEADER_COUNT_LIMIT {
            return Err(refuse(
                ErrorCode::HeadersTooLarge,
                format!("more than {HEADER_COUNT_LIMIT} headers"),
            ));
        }
        headers.push((name.to_string(), value.to_string()));
    }
    Ok(headers)
}

/// The connection's bytes after the head: first those read with it, then the socket's, each
/// read by the deadline, at most [`RAW_BODY_LIMIT`] in all. A failure is kept for the caller
/// (the `Read` error only says that there is one).
struct Source<'a> {
    stream: &'a mut TcpStream,
    pending: Vec<u8>,
    at: usize,
    read: usize,
    deadline: Instant,
    failure: Option<Failure>,
}

/// The most bytes read after the head: a chunked body's framing included.
const RAW_BODY_LIMIT: usize = 4 * BODY_LIMIT;

impl Read for Source<'_> {
    fn read(&mut self, out: &mut [u8]) -> std::io::Result<usize> {
        if self.at < self.pending.len() {
            let n = out.len().min(self.pending.len() - self.at);
            out[..n].copy_from_slice(&self.pending[self.at..self.at + n]);
            self.at += n;
            return Ok(n);
        }
        let room = RAW_BODY_LIMIT.saturating_sub(self.read).min(out.len());
        let result = if room == 0 {
            Err(too_large())
        } else {
            read_by(self.stream, &mut out[..room], self.deadline)
        };
        match result {
            Ok(n) => {
                self.read += n;
                Ok(n)
            }
            Err(f) => {
                self.failure = Some(f);
                Err(std::io::Error::other("see Source::failure"))
            }
        }
    }
}

/// A chunked body, decoded (RFC 9112 7.1): chunk sizes in hex, extensions ignored, trailers
/// read and dropped. Lines are at most [`LINE_LIMIT`] bytes, trailers at most
/// [`HEADER_COUNT_LIMIT`].
struct Chunked<R> {
    inner: R,
    left: u64,
    done: bool,
}

const LINE_LIMIT: usize = 1024;

fn bad(msg: &str) -> std::io::Error {
    std::io::Error::new(ErrorKind::InvalidData, msg.to_string())
}

/// One line (without its CRLF or LF), at most `LINE_LIMIT` bytes.
fn read_line(r: &mut impl std::io::BufRead) -> std::io::Result<Vec<u8>> {
    let mut line = Vec::new();
    loop {
        let buf = r.fill_buf()?;
        if buf.is_empty() {
            return Err(ErrorKind::UnexpectedEof.into());
        }
        let (n, end) = match buf.iter().position(|&b| b == b'\n') {
            Some(k) => (k + 1, true),
            None => (buf.len(), false),
        };
        line.extend_from_slice(&buf[..n]);
        r.consume(n);
        if line.len() > LINE_LIMIT + 2 {
            return Err(bad("a chunk line is too long"));
        }
        if end {
            line.pop();
            if line.last() == Some(&b'\r') {
                line.pop();
            }
            return Ok(line);
        }
    }
}

impl<R: std::io::BufRead> Read for Chunked<R> {
    fn read(&mut self, out: &mut [u8]) -> std::io::Result<usize> {
        if self.done || out.is_empty() {
            return Ok(0);
        }
        if self.left == 0 {
            let line = read_line(&mut self.inner)?;
            let size = line.split(|&b| b == b';').next().unwrap_or(&[]);
            let size = std::str::from_utf8(size)
                .ok()
                .map(|t| t.trim_matches([' ', '\t']))
                .filter(|t| !t.is_empty() && t.len() <= 15)
                .and_then(|t| u64::from_str_radix(t, 16).ok())
                .filter(|_| {
                    size.iter()
                        .all(|b| b.is_ascii_hexdigit() || b" \t".contains(b))
                })
                .ok_or_else(|| bad("malformed chunk size"))?;
            if size == 0 {
                for _ in 0..=HEADER_COUNT_LIMIT {
                    if read_line(&mut self.inner)?.is_empty() {
                        self.done = true;
                        return Ok(0);
                    }
                }
                return Err(bad("too many trailer lines"));
            }
            self.left = size;
        }
        let want = out.len().min(self.left.min(usize::MAX as u64) as usize);
        let n = self.inner.read(&mut out[..want])?;
        if n == 0 {
            return Err(ErrorKind::UnexpectedEof.into());
        }
        self.left -= n as u64;
        if self.left == 0 && !read_line(&mut self.inner)?.is_empty() {
            return Err(bad("a chunk is longer than its size"));
        }
        Ok(n)
    }
}

/// Reads the body `head` announces, by `deadline`: with a `Content-Length` of at most
/// [`BODY_LIMIT`] (413 up front otherwise) exactly that many bytes; chunked, through
/// `Read::take(BODY_LIMIT + 1)` (413 when it holds more); without either, none.
pub fn read_body(
    stream: &mut TcpStream,
    head: &Head,
    deadline: Instant,
) -> Result<Vec<u8>, Failure> {
    let length = match framing(head)? {
        Framing::Empty => return Ok(Vec::new()),
        Framing::Length(n) => Some(n),
        Framing::Chunked => None,
    };
    let expects_continue = head
        .get("Expect")
        .is_some_and(|e| e.eq_ignore_ascii_case("100-continue"));
    if expects_continue && head.rest.is_empty() && length != Some(0) {
        // The client waits for this before it sends the body (a failure shows when reading).
        let _ = stream.set_write_timeout(Some(DEADLINE));
        let _ = stream.write_all(b"HTTP/1.1 100 Continue\r\n\r\n");
    }
    let mut source = Source {
        stream,
        pending: head.rest.clone(),
        at: 0,
        read: 0,
        deadline,
        failure: None,
    };
    let mut body = Vec::new();
    let result = read_framed(&mut source, length, &mut body);
    match result {
        Ok(()) if body.len() > BODY_LIMIT => Err(too_large()),
        Ok(()) => Ok(body),
        Err(e) => Err(match source.failure.take() {
            Some(f) => f,
            None if e.kind() == ErrorKind::UnexpectedEof => refuse(
                ErrorCode::BadRequest,
                format!(
                    "the body ended early (after {} bytes{})",
                    body.len(),
                    length.map_or(String::new(), |n| format!(" of its Content-Length {n}"))
                ),
            ),
            None => refuse(
                ErrorCode::BadRequest,
                format!("malformed chunked body: {e}"),
            ),
        }),
    }
}

/// How a request's body is framed.
enum Framing {
    /// No body (neither `Transfer-Encoding` nor `Content-Length`).
    Empty,
    /// `Content-Length` bytes, at most [`BODY_LIMIT`].
    Length(u64),
    Chunked,
}

/// The framing `head` announces: one `Transfer-Encoding: chunked` or one `Content-Length`
/// (repeated alike at most), never both.
fn framing(head: &Head) -> Result<Framing, Failure> {
    let encodings: Vec<&str> = head.all("Transfer-Encoding").collect();
    let lengths: Vec<&str> = head.all("Content-Length").collect();
    let chunked = match (&encodings[..], &lengths[..]) {
        ([], _) => false,
        ([te], []) if te.eq_ignore_ascii_case("chunked") => true,
        ([_], []) => {
            return Err(refuse(
                ErrorCode::BadRequest,
                "the only Transfer-Encoding accepted is chunked",
            ));
        }
        _ => {
            return Err(refuse(
                ErrorCode::BadRequest,
                "one Transfer-Encoding (chunked) or one Content-Length, not both",
            ));
        }
    };
    if chunked {
        return Ok(Framing::Chunked);
    }
    match &lengths[..] {
        [] => Ok(Framing::Empty),
        [l, rest @ ..] if rest.iter().all(|r| r == l) => {
            if l.is_empty() || !l.bytes().all(|b| b.is_ascii_digit()) {
                return Err(refuse(
                    ErrorCode::BadRequest,
                    format!("malformed Content-Length {l:?}"),
                ));
            }
            // Too many digits to parse is too large too.
            let length = l.parse::<u64>().unwrap_or(u64::MAX);
            if length > BODY_LIMIT as u64 {
                return Err(too_large());
            }
            Ok(Framing::Length(length))
        }
        _ => Err(refuse(
            ErrorCode::BadRequest,
            "conflicting Content-Length headers",
        )),
    }
}

/// Reads `length` bytes of `source` into `body`, or (`None`) its chunked body, at most
/// [`BODY_LIMIT`] + 1 bytes decoded.
fn read_framed(
    source: &mut Source<'_>,
    length: Option<u64>,
    body: &mut Vec<u8>,
) -> std::io::Result<()> {
    match length {
        Some(n) => source.take(n).read_to_end(body).and_then(|got| {
            if got as u64 == n {
                Ok(())
            } else {
                Err(ErrorKind::UnexpectedEof.into())
            }
        }),
        None => {
            let mut decoded = Chunked {
                inner: std::io::BufReader::with_capacity(8192, source),
                left: 0,
                done: false,
            };
            (&mut decoded)
                .take(BODY_LIMIT as u64 + 1)
                .read_to_end(body)
                .map(|_| ())
        }
    }
}

fn too_large() -> Failure {
    refuse(
        ErrorCode::TooLarge,
        format!("request bodies are limited to {} KiB", BODY_LIMIT / 1024),
    )
}

fn reason(status: u16) -> &'static str {
    match status {
        200 => "OK",
        201 => "Created",
        204 => "No Content",
        400 => "Bad Request",
        403 => "Forbidden",
        404 => "Not Found",
        408 => "Request Timeout",
        409 => "Conflict",
        411 => "Length Required",
        413 => "Content Too Large",
        431 => "Request Header Fields Too Large",
        500 => "Internal Server Error",
        _ => "",
    }
}

/// Writes one answer (no body for HEAD) and closes the connection. With `unread` (the request
/// was refused before its body was read), what the client still sends is read and dropped for
/// a moment (at most 1 MiB, at most 1 s), so that closing with unread data does not reset the
/// connection before the client has the answer.
pub fn respond(
    mut stream: TcpStream,
    status: u16,
    content_type: &str,
    body: &[u8],
    head_only: bool,
    unread: bool,
) {
    let mut out = format!(
        "HTTP/1.1 {status} {}\r\nContent-Type: {content_type}\r\nContent-Length: {}\r\n\
         Connection: close\r\nCache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\n\
         Referrer-Policy: no-referrer\r\nContent-Security-Policy: default-src 'self'; \
         frame-ancestors 'none'; base-uri 'none'; form-action 'self'\r\n\r\n",
        reason(status),
        body.len()
    )
    .into_bytes();
    if !head_only {
        out.extend_from_slice(body);
    }
    let _ = stream.set_write_timeout(Some(DEADLINE));
    if stream
        .write_all(&out)
        .and_then(|()| stream.flush())
        .is_err()
    {
        return;
    }
    let _ = stream.shutdown(Shutdown::Write);
    if !unread {
        return;
    }
    let until = Instant::now() + Duration::from_secs(1);
    let mut chunk = [0u8; 16 * 1024];
    let mut drained = 0usize;
    while drained < 1 << 20 {
        let left = until.saturating_duration_since(Instant::now());
        if left.is_zero() || stream.set_read_timeout(Some(left)).is_err() {
            break;
        }
        match stream.read(&mut chunk) {
            Ok(0) | Err(_) => break,
            Ok(n) => drained += n,
        }
    }
}
