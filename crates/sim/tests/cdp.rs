//! A tiny Chrome DevTools Protocol client for the page tests: headless Chromium on a fresh
//! profile, one page target attached over the browser's websocket (flat sessions), console
//! errors and uncaught exceptions collected from the moment the page starts loading.

use serde_json::{json, Value};
use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use tungstenite::{stream::MaybeTlsStream, Message, WebSocket};

pub struct Browser {
    child: Child,
    ws: WebSocket<MaybeTlsStream<TcpStream>>,
    next_id: u64,
    session: Option<String>,
    profile: PathBuf,
    /// Console errors, uncaught exceptions and error log entries, as text.
    pub errors: Vec<String>,
}

/// Chromium, found or installed the project's way (`dancebot setup browser`). `None` (with
/// the reason) only where it cannot be installed; CI sets `DANCEBOT_REQUIRE_BROWSER` so
/// there a missing browser fails instead.
pub fn chromium() -> Option<PathBuf> {
    static SETUP: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _one_at_a_time = SETUP.lock().unwrap_or_else(|p| p.into_inner());
    match dancebot_sim::browser::setup_browser() {
        Ok(s) => Some(s.binary),
        Err(e) if std::env::var_os("DANCEBOT_REQUIRE_BROWSER").is_some() => {
            panic!("DANCEBOT_REQUIRE_BROWSER is set and no browser could be had: {e}")
        }
        Err(e) => {
            eprintln!("SKIPPED: the page's browser test needs Chromium, which cannot be installed here: {e}");
            None
        }
    }
}

impl Browser {
    pub fn launch(binary: &Path) -> Browser {
        let profile = std::env::temp_dir().join(format!(
            "dancebot-chromium-{}-{:?}",
            std::process::id(),
            std::thread::current().id()
        ));
        let _ = std::fs::remove_dir_all(&profile);
        let mut child = Command::new(binary)
            .args(dancebot_sim::browser::HEADLESS_FLAGS)
            .arg("--remote-debugging-port=0")
            .arg(format!("--user-data-dir={}", profile.display()))
            .arg("--window-size=1280,900")
            .arg("about:blank")
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("starting {}: {e}", binary.display()));
        // Chromium prints where its DevTools listen on stderr; the rest of stderr is drained
        // by the thread so the pipe never fills and blocks the browser.
        let stderr = child.stderr.take().unwrap();
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if let Some(url) = line.strip_prefix("DevTools listening on ") {
                    let _ = tx.send(url.trim().to_string());
                }
            }
        });
        let url = rx
            .recv_timeout(Duration::from_secs(30))
            .expect("Chromium printed no DevTools address within 30 s");
        let (ws, _) = tungstenite::connect(url.as_str()).expect("connecting to DevTools");
        if let MaybeTlsStream::Plain(s) = ws.get_ref() {
            s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
        }
        Browser {
            child,
            ws,
            next_id: 1,
            session: None,
            profile,
            errors: Vec::new(),
        }
    }

    fn note_event(&mut self, v: &Value) {
        let p = &v["params"];
        match v["method"].as_str() {
            Some("Runtime.consoleAPICalled") if p["type"] == "error" || p["type"] == "assert" => {
                let args: Vec<String> = p["args"]
                    .as_array()
                    .into_iter()
                    .flatten()
                    .map(|a| a["value"].to_string())
                    .collect();
                self.errors
                    .push(format!("console.error: {}", args.join(" ")));
            }
            Some("Runtime.exceptionThrown") => {
                let d = &p["exceptionDetails"];
                self.errors.push(format!(
                    "uncaught: {} {}",
                    d["text"], d["exception"]["description"]
                ));
            }
            Some("Log.entryAdded") if p["entry"]["level"] == "error" => {
                self.errors
                    .push(format!("log: {} {}", p["entry"]["text"], p["entry"]["url"]));
            }
            _ => {}
        }
    }

    /// Sends one command (to the page session once attached) and waits for its answer.
    pub fn call(&mut self, method: &str, params: Value) -> Value {
        let id = self.next_id;
        self.next_id += 1;
        let mut msg = json!({ "id": id, "method": method, "params": params });
        if let Some(s) = &self.session {
            msg["sessionId"] = json!(s);
        }
        self.ws
            .send(Message::text(msg.to_string()))
            .expect("sending to DevTools");
        loop {
            let m = self.ws.read().expect("reading from DevTools");
            let Message::Text(text) = m else { continue };
            let v: Value = serde_json::from_str(&text).expect("DevTools sends JSON");
            if v["id"] == json!(id) {
                assert!(v.get("error").is_none(), "{method}: {}", v["error"]);
                return v["result"].clone();
            }
            self.note_event(&v);
        }
    }

    /// Opens `url` in a new page and waits until the page says it is ready.
    pub fn open(&mut self, url: &str) {
        let t = self.call("Target.createTarget", json!({ "url": "about:blank" }));
        let target = t["targetId"].as_str().unwrap().to_string();
        let a = self.call(
            "Target.attachToTarget",
            json!({ "targetId": target, "flatten": true }),
        );
        self.session = Some(a["sessionId"].as_str().unwrap().to_string());
        for domain in ["Runtime.enable", "Log.enable", "Page.enable"] {
            self.call(domain, json!({}));
        }
        self.call(
            "Emulation.setDeviceMetricsOverride",
            json!({ "width": 1280, "height": 900, "deviceScaleFactor": 1, "mobile": false }),
        );
        self.call("Page.navigate", json!({ "url": url }));
        self.wait_for("window.__dancebot && window.__dancebot.ready", 20.0);
    }

    /// Evaluates `expr` in the page (promises awaited) and returns its value.
    pub fn eval(&mut self, expr: &str) -> Value {
        let r = self.call(
            "Runtime.evaluate",
            json!({ "expression": expr, "returnByValue": true, "awaitPromise": true }),
        );
        if let Some(e) = r.get("exceptionDetails") {
            panic!("{expr}: {}", e["exception"]["description"]);
        }
        r["result"]["value"].clone()
    }

    /// Polls `expr` until it is true; panics after `secs`.
    pub fn wait_for(&mut self, expr: &str, secs: f64) {
        let t0 = Instant::now();
        loop {
            let r = self.call(
                "Runtime.evaluate",
                json!({ "expression": format!("!!({expr})"), "returnByValue": true }),
            );
            if r["result"]["value"] == json!(true) {
                return;
            }
            assert!(
                t0.elapsed().as_secs_f64() < secs,
                "page: `{expr}` not true after {secs} s; errors: {:?}",
                self.errors
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// Lets the page run for `secs` of wall time, collecting its events.
    pub fn pause(&mut self, secs: f64) {
        let t0 = Instant::now();
        while t0.elapsed().as_secs_f64() < secs {
            self.call("Runtime.evaluate", json!({ "expression": "0" }));
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// A screenshot of the viewport: (width, height, RGBA rows).
    pub fn screenshot(&mut self) -> Screenshot {
        let r = self.call("Page.captureScreenshot", json!({ "format": "png" }));
        let bytes = unbase64(r["data"].as_str().unwrap());
        let dec = png::Decoder::new(std::io::Cursor::new(bytes));
        let mut reader = dec.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).unwrap();
        let channels = info.color_type.samples();
        Screenshot {
            width: info.width as usize,
            height: info.height as usize,
            channels,
            pixels: buf,
        }
    }

    /// A left click at page coordinates (CSS pixels).
    pub fn click(&mut self, x: f64, y: f64) {
        for kind in ["mousePressed", "mouseReleased"] {
            self.call(
                "Input.dispatchMouseEvent",
                json!({ "type": kind, "x": x, "y": y, "button": "left", "clickCount": 1 }),
            );
        }
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.profile);
    }
}

pub struct Screenshot {
    pub width: usize,
    pub height: usize,
    pub channels: usize,
    pub pixels: Vec<u8>,
}

impl Screenshot {
    pub fn rgb(&self, x: usize, y: usize) -> [u8; 3] {
        let i = (y * self.width + x) * self.channels;
        [self.pixels[i], self.pixels[i + 1], self.pixels[i + 2]]
    }
}

fn unbase64(s: &str) -> Vec<u8> {
    use base64::Engine as _;
    base64::engine::general_purpose::STANDARD
        .decode(s)
        .expect("DevTools sends base64")
}
