//! Serving: the listening socket, a thread per connection, who may call (the `Host` and
//! `Origin` checks and the server's token, kept beside the log).

use std::path::PathBuf;

use anyhow::Context;

use super::{ErrorCode, PAGE, Play, Reply, http};

/// Where the server's token is kept: beside the log (`<log>.token`, readable by its owner
/// only), so that a server restarted on the same log keeps it and an open page goes on.
pub fn token_path(log: &std::path::Path) -> PathBuf {
    let mut name = log.file_name().unwrap_or_default().to_os_string();
    name.push(".token");
    log.with_file_name(name)
}

fn is_token_text(t: &str) -> bool {
    t.len() == 32
        && t.bytes()
            .all(|b| b.is_ascii_hexdigit() && !b.is_ascii_uppercase())
}

/// The token kept at `path`, or a fresh one written there: 32 hex digits from the thread RNG
/// (seeded by the OS, never by the experiment's seed: no experiment number depends on it).
pub(super) fn server_token(path: &std::path::Path) -> anyhow::Result<String> {
    use std::io::Write;
    if let Ok(t) = std::fs::read_to_string(path)
        && is_token_text(t.trim())
    {
        restrict(path);
        return Ok(t.trim().to_string());
    }
    let token = format!("{:032x}", rand::random::<u128>());
    let mut options = std::fs::OpenOptions::new();
    options.write(true).create(true).truncate(true);
    #[cfg(unix)]
    std::os::unix::fs::OpenOptionsExt::mode(&mut options, 0o600);
    let mut f = options
        .open(path)
        .with_context(|| format!("writing the server's token to {}", path.display()))?;
    restrict(path);
    f.write_all(format!("{token}\n").as_bytes())
        .and_then(|()| f.sync_data())
        .with_context(|| format!("writing the server's token to {}", path.display()))?;
    Ok(token)
}

/// Owner-only permissions (best effort).
fn restrict(path: &std::path::Path) {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let _ = std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o600));
    }
    #[cfg(not(unix))]
    let _ = path;
}

/// Equal secrets, in time that depends only on their lengths.
fn same_secret(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |d, (x, y)| d | (x ^ y)) == 0
}

/// The page itself (and the favicon): served to anyone this server's `Host` check lets in,
/// without the token, so that the printed address opens.
fn is_public(method: &str, path: &str) -> bool {
    matches!(method, "GET" | "HEAD")
        && (path == "/favicon.ico" || PAGE.iter().any(|(p, _, _)| *p == path))
}

/// Who may call a server bound to `port`: see [`Gate::admit`].
struct Gate {
    port: u16,
    token: String,
    token_file: PathBuf,
}

impl Gate {
    /// Admits `head` or says why not (403): its `Host` must be this server's (against DNS
    /// rebinding), a request other than GET and HEAD must come with no `Origin` or this
    /// server's (against cross-site forms and fetches), and every request but the page's own
    /// must carry the token.
    fn admit(&self, head: &http::Head) -> Result<(), Reply> {
        let port = self.port;
        let own = [format!("127.0.0.1:{port}"), format!("localhost:{port}")];
        let hosts: Vec<&str> = head.all("Host").collect();
        let [host] = hosts[..] else {
            return Err(Reply::error(
                ErrorCode::Forbidden,
                format!(
                    "a request needs exactly one Host header, {} or {}",
                    own[0], own[1]
                ),
            ));
        };
        if !own.iter().any(|o| o.eq_ignore_ascii_case(host)) {
            return Err(Reply::error(
                ErrorCode::Forbidden,
                format!(
                    "Host {host:?} is not this server: open http://127.0.0.1:{port}/ (or \
                     localhost:{port})"
                ),
            ));
        }
        if !matches!(head.method.as_str(), "GET" | "HEAD") {
            for origin in head.all("Origin") {
                if !own
                    .iter()
                    .any(|o| origin.eq_ignore_ascii_case(&format!("http://{o}")))
                {
                    return Err(Reply::error(
                        ErrorCode::Forbidden,
                        format!(
                            "cross-origin request refused: {} from Origin {origin:?}, not this \
                             server's page (http://127.0.0.1:{port})",
                            head.method
                        ),
                    ));
                }
            }
        }
        if is_public(&head.method, head.path()) {
            return Ok(());
        }
        let tokens: Vec<&str> = head.all("X-Hari-Token").collect();
        match tokens[..] {
            [t] if same_secret(t.as_bytes(), self.token.as_bytes()) => Ok(()),
            _ => Err(Reply::error(
                ErrorCode::Forbidden,
                format!(
                    "missing or wrong X-Hari-Token: open the address `hari play` printed in \
                     its terminal when it started (http://127.0.0.1:{port}/?token=…); the \
                     token is also in {}",
                    self.token_file.display()
                ),
            )),
        }
    }
}

/// An admitted request, read whole, for the thread that holds [`Play`]; its answer goes back
/// on `reply`.
struct Admitted {
    method: String,
    target: String,
    tab: Option<String>,
    body: String,
    reply: std::sync::mpsc::Sender<Reply>,
}

/// One connection, on its own thread: reads one request (within [`http`]'s limits), admits it
/// or not, has `play` answer it, writes the answer.
fn connection(
    mut stream: std::net::TcpStream,
    gate: &Gate,
    play: &std::sync::mpsc::Sender<Admitted>,
) {
    let deadline = std::time::Instant::now() + http::DEADLINE;
    let refused = |f: http::Failure| match f {
        http::Failure::Refuse(code, msg) => Some(Reply::error(code, msg)),
        http::Failure::Gone => None,
    };
    let head = match http::read_head(&mut stream, deadline) {
        Ok(head) => head,
        Err(f) => {
            if let Some(r) = refused(f) {
                http::respond(
                    stream,
                    r.status,
                    r.content_type,
                    r.body.as_bytes(),
                    false,
                    true,
                );
            }
            return;
        }
    };
    let head_only = head.method == "HEAD";
    let (reply, unread) = match gate.admit(&head) {
        Err(r) => (r, true),
        Ok(()) => match http::read_body(&mut stream, &head, deadline) {
            Err(f) => match refused(f) {
                Some(r) => (r, true),
                None => return,
            },
            Ok(body) => match String::from_utf8(body) {
                Err(_) => (
                    Reply::error(ErrorCode::BadRequest, "the request body is not UTF-8 text"),
                    false,
                ),
                Ok(body) => {
                    let (tx, rx) = std::sync::mpsc::channel();
                    let rq = Admitted {
                        // HEAD is answered as GET is (every GET only reads), without the body.
                        method: if head_only {
                            "GET".into()
                        } else {
                            head.method.clone()
                        },
                        target: head.target.clone(),
                        tab: head.get("X-Hari-Tab").map(str::to_string),
                        body,
                        reply: tx,
                    };
                    match play.send(rq).ok().and_then(|()| rx.recv().ok()) {
                        Some(r) => (r, false),
                        None => return, // the server is stopping
                    }
                }
            },
        },
    };
    http::respond(
        stream,
        reply.status,
        reply.content_type,
        reply.body.as_bytes(),
        head_only,
        unread,
    );
}

/// The most connections read at once; the next waits in the listen queue until one ends.
pub const CONNECTION_LIMIT: usize = 32;

/// Serves `play` on 127.0.0.1:`port` (0: any free port) until the process ends; `ready` gets
/// the address to open (with the token) once the socket listens. Each connection is read and
/// answered on its own thread (at most [`CONNECTION_LIMIT`] at once), so that a slow client
/// holds up only itself; every request is handled on this thread, one at a time (π̂ and ψθ
/// stay on it).
pub fn serve(mut play: Play, port: u16, ready: impl FnOnce(&str)) -> anyhow::Result<()> {
    use std::sync::{Arc, Condvar, Mutex, mpsc};
    let listener = std::net::TcpListener::bind(("127.0.0.1", port))
        .with_context(|| format!("listening on 127.0.0.1:{port}"))?;
    let addr = listener.local_addr().context("the listening address")?;
    let gate = Arc::new(Gate {
        port: addr.port(),
        token: play.token.clone(),
        token_file: token_path(&play.log.path),
    });
    let (to_play, requests) = mpsc::channel::<Admitted>();
    let open = Arc::new((Mutex::new(0usize), Condvar::new()));
    std::thread::Builder::new()
        .name("hari-play-accept".into())
        .spawn(move || {
            for stream in listener.incoming() {
                let stream = match stream {
                    Ok(s) => s,
                    Err(e) => {
                        // (e.g. out of file descriptors: wait a moment rather than spin)
                        eprintln!("hari play: accepting a connection: {e}");
                        std::thread::sleep(std::time::Duration::from_millis(50));
                        continue;
                    }
                };
                {
                    let (count, freed) = &*open;
                    let mut n = count.lock().unwrap_or_else(|e| e.into_inner());
                    while *n >= CONNECTION_LIMIT {
                        n = freed.wait(n).unwrap_or_else(|e| e.into_inner());
                    }
                    *n += 1;
                }
                let (gate, to_play, slot) = (gate.clone(), to_play.clone(), open.clone());
                let spawned = std::thread::Builder::new()
                    .name("hari-play-connection".into())
                    .spawn(move || {
                        connection(stream, &gate, &to_play);
                        let (count, freed) = &*slot;
                        *count.lock().unwrap_or_else(|e| e.into_inner()) -= 1;
                        freed.notify_one();
                    });
                if let Err(e) = spawned {
                    eprintln!("hari play: starting a connection thread: {e}");
                    let (count, _) = &*open;
                    *count.lock().unwrap_or_else(|e| e.into_inner()) -= 1;
                }
            }
        })
        .context("starting the accept thread")?;
    ready(&play.url(addr));
    for rq in requests {
        let reply = play.handle(&rq.method, &rq.target, rq.tab.as_deref(), &rq.body);
        let _ = rq.reply.send(reply);
    }
    anyhow::bail!("hari play: the accept thread stopped")
}

impl Play {
    /// The address to open: this server's page, with its token.
    pub fn url(&self, addr: std::net::SocketAddr) -> String {
        format!("http://{addr}/?token={}", self.token)
    }
}
