//! The page's app: the link to the box and the cockpit, or a recording replayed in the page.

use crate::controls::BoxPanel;
use crate::local::{LocalReplay, Picker};
use eframe::wasm_bindgen::JsCast as _;
use eframe::wasm_bindgen::closure::Closure;
use glass_display::ui::replay::{ReplayRequest, ReplayView};
use glass_display::ui::{STALE_SECS, apply_style, cockpit_ui, register_pipelines};
use glass_display::wire::State;
use std::cell::RefCell;
use std::rc::Rc;
use std::sync::Arc;

/// First and longest wait before reconnecting, s.
const BACKOFF_SECS: (f64, f64) = (0.25, 4.0);

pub fn start() {
    let web_options = eframe::WebOptions {
        // egui-wgpu 0.37 asks for WebGPU outside secure contexts too (a box on a cockpit
        // Wi-Fi serves plain HTTP, where browsers give none): WebGL2 only.
        wgpu_options: egui_wgpu::WgpuConfiguration {
            wgpu_setup: egui_wgpu::WgpuSetup::CreateNew(egui_wgpu::WgpuSetupCreateNew {
                instance_descriptor: wgpu::InstanceDescriptor {
                    backends: wgpu::Backends::GL,
                    ..wgpu::InstanceDescriptor::new_without_display_handle()
                },
                ..egui_wgpu::WgpuSetupCreateNew::without_display_handle()
            }),
            ..Default::default()
        },
        // As the window and the headless host: frames equal the snapshots.
        dithering: false,
        ..Default::default()
    };
    wasm_bindgen_futures::spawn_local(async move {
        let Some(document) = web_sys::window().and_then(|w| w.document()) else {
            return;
        };
        let Some(canvas) = document
            .get_element_by_id("cockpit")
            .and_then(|e| e.dyn_into::<web_sys::HtmlCanvasElement>().ok())
        else {
            return;
        };
        let started = eframe::WebRunner::new()
            .start(
                canvas,
                web_options,
                Box::new(|cc| Ok(Box::new(Page::new(cc)))),
            )
            .await;
        if let (Err(e), Some(status)) = (started, document.get_element_by_id("status")) {
            status.set_text_content(Some(&format!("the cockpit could not start: {e:?}")));
        }
    });
}

/// The WebSocket to the box, reopened with backoff when it drops.
struct Link {
    url: String,
    socket: Option<(ewebsock::WsSender, ewebsock::WsReceiver)>,
    open: bool,
    retry_at: f64,
    backoff: f64,
}

impl Link {
    fn new() -> Self {
        let location = web_sys::window().map(|w| w.location());
        let host = location
            .as_ref()
            .and_then(|l| l.host().ok())
            .unwrap_or_default();
        Self {
            url: format!("ws://{host}/state"),
            socket: None,
            open: false,
            retry_at: 0.0,
            backoff: BACKOFF_SECS.0,
        }
    }

    /// The newest state that arrived since the last call; reconnects when due.
    fn poll(&mut self, now: f64, ctx: &egui::Context) -> Option<State> {
        if self.socket.is_none() && now >= self.retry_at {
            let wake = ctx.clone();
            self.socket = ewebsock::connect_with_wakeup(
                self.url.clone(),
                ewebsock::Options::default(),
                move || wake.request_repaint(),
            )
            .ok();
            if self.socket.is_none() {
                self.drop_link(now);
            }
        }
        let mut newest = None;
        let mut dropped = false;
        if let Some((_, rx)) = &self.socket {
            while let Some(event) = rx.try_recv() {
                match event {
                    ewebsock::WsEvent::Opened => self.open = true,
                    ewebsock::WsEvent::Message(ewebsock::WsMessage::Text(text)) => {
                        if let Ok(s) = serde_json::from_str::<State>(&text) {
                            newest = Some(s);
                        }
                    }
                    ewebsock::WsEvent::Message(_) => {}
                    ewebsock::WsEvent::Error(_) | ewebsock::WsEvent::Closed => dropped = true,
                }
            }
        }
        if dropped {
            self.drop_link(now);
        } else if newest.is_some() {
            self.backoff = BACKOFF_SECS.0;
        }
        newest
    }

    fn drop_link(&mut self, now: f64) {
        self.socket = None;
        self.open = false;
        self.retry_at = now + self.backoff;
        self.backoff = (self.backoff * 2.0).min(BACKOFF_SECS.1);
    }
}

/// What the page shows: the box's live stream, or a recording opened in the page.
enum Showing {
    Live(Link),
    Replay(Box<LocalReplay>),
}

struct Page {
    showing: Showing,
    /// The newest state from the box and when it arrived (egui time, s).
    state: Option<(State, f64)>,
    night: bool,
    picker: Picker,
    /// The controls that change the box, behind the pairing code.
    panel: BoxPanel,
    /// The last file that could not be opened: why, and until when it shows (egui time).
    error: Option<(String, f64)>,
    /// For the benchmark (`benches/page.py`) and the tests: see [`Probe`].
    probe: Probe,
}

/// How long a file's error stays on the screen, s.
const ERROR_SECS: f64 = 10.0;

/// What scripts (the benchmark, the tests) read from and send to the page, as
/// `window.glassAhrs`:
/// - `latencyMs`: per new state drawn, the ms from the estimate to the frame that draws it;
///   `frameMs`: each frame's CPU time (the newest 2000 of each);
/// - `view`: what the page shows now (`showing`: `"live"` or `"replay"`, and for a replay
///   `name`, `positionS`, `lengthS`, `playing`, `speed`, `gpsOff`, `mode`), `error`, and
///   the box panel's `paired` and `boxNote` (the box's last answer);
/// - `buttons`: the centre of each of the page's own buttons drawn in the last frame, CSS
///   px from the canvas's top left (`night`, `open`, `box`, `live`, and in the box panel
///   `pair`, `level`, `recordStart` or `recordStop`, `close`), for a script that clicks;
/// - `control(command, value)`: the replay's controls, as the bar's buttons give them:
///   `"play"`, `"pause"`, `"speed"` (×), `"seek"` (s), `"gpsOff"` (1 or 0).
struct Probe {
    latency_ms: js_sys::Array,
    frame_ms: js_sys::Array,
    object: js_sys::Object,
    controls: Rc<RefCell<Vec<ReplayRequest>>>,
    /// Kept alive for as long as the page: JavaScript calls it.
    control: Closure<dyn FnMut(String, f64)>,
    /// What `view` and `buttons` last published: they are published again only when they
    /// change, not as new JavaScript objects every frame.
    last_view: String,
    last_buttons: String,
}

impl Probe {
    fn new() -> Self {
        let controls = Rc::new(RefCell::new(Vec::new()));
        let queue = Rc::clone(&controls);
        let control = Closure::<dyn FnMut(String, f64)>::new(move |cmd: String, value: f64| {
            let r = match cmd.as_str() {
                "play" => ReplayRequest::Play,
                "pause" => ReplayRequest::Pause,
                "speed" => ReplayRequest::Speed(value),
                "seek" => ReplayRequest::Seek(value),
                "gpsOff" => ReplayRequest::GpsOff(value != 0.0),
                _ => return,
            };
            let mut q = queue.borrow_mut();
            // Bounded: a script cannot grow the page without limit.
            if q.len() < 64 {
                q.push(r);
            }
        });
        let probe = Self {
            latency_ms: js_sys::Array::new(),
            frame_ms: js_sys::Array::new(),
            object: js_sys::Object::new(),
            controls,
            control,
            last_view: String::new(),
            last_buttons: String::new(),
        };
        let obj = &probe.object;
        let _ = js_sys::Reflect::set(obj, &"latencyMs".into(), &probe.latency_ms);
        let _ = js_sys::Reflect::set(obj, &"frameMs".into(), &probe.frame_ms);
        let _ = js_sys::Reflect::set(obj, &"control".into(), probe.control.as_ref());
        if let Some(w) = web_sys::window() {
            let _ = js_sys::Reflect::set(&w, &"glassAhrs".into(), obj);
        }
        probe
    }

    fn push(list: &js_sys::Array, v: f64) {
        if list.length() >= 2000 {
            list.shift();
        }
        list.push(&v.into());
    }

    /// Publishes the buttons' centres as `window.glassAhrs.buttons`.
    fn buttons(&mut self, buttons: &[(&'static str, egui::Rect)]) {
        let signature = format!("{buttons:?}");
        if signature == self.last_buttons {
            return;
        }
        self.last_buttons = signature;
        let b = js_sys::Object::new();
        for (name, rect) in buttons {
            let c = rect.center();
            let xy = js_sys::Array::of2(&f64::from(c.x).into(), &f64::from(c.y).into());
            let _ = js_sys::Reflect::set(&b, &(*name).into(), &xy);
        }
        let _ = js_sys::Reflect::set(&self.object, &"buttons".into(), &b);
    }

    /// Publishes what the page shows now as `window.glassAhrs.view`.
    /// `replay` is the replay screen drawn this frame (`None`: the box's stream).
    fn view(&mut self, replay: Option<&ReplayView>, error: Option<&str>, panel: &BoxPanel) {
        let signature = format!(
            "{:?} {:?} {error:?} {} {:?}",
            replay.map(|v| (
                &v.name,
                v.position_secs,
                v.length_secs,
                v.playing,
                v.speed,
                v.gps_off
            )),
            replay.and_then(|v| v.estimate.map(|e| e.mode)),
            panel.paired(),
            panel.note()
        );
        if signature == self.last_view {
            return;
        }
        self.last_view = signature;
        let v = js_sys::Object::new();
        let set = |k: &str, x: &wasm_bindgen::JsValue| {
            let _ = js_sys::Reflect::set(&v, &k.into(), x);
        };
        match replay {
            None => set("showing", &"live".into()),
            Some(view) => {
                set("showing", &"replay".into());
                set("name", &view.name.as_str().into());
                set("positionS", &view.position_secs.into());
                set("lengthS", &view.length_secs.into());
                set("playing", &view.playing.into());
                set("speed", &view.speed.into());
                set("gpsOff", &view.gps_off.into());
                let mode = view.estimate.map_or("none", |e| e.mode.as_str());
                set("mode", &mode.into());
            }
        }
        if let Some(e) = error {
            set("error", &e.into());
        }
        set("paired", &panel.paired().into());
        if let Some(n) = panel.note() {
            set("boxNote", &n.into());
        }
        let _ = js_sys::Reflect::set(&self.object, &"view".into(), &v);
    }

    /// The wall clock as the page sees it, ms since the epoch (`Date.now()`: the clock the
    /// box's `SystemTime` reads; `performance.timeOrigin + now()` can stand tens of ms
    /// apart from it).
    fn now_unix_ms() -> f64 {
        js_sys::Date::now()
    }
}

/// Is the page full screen?
fn fullscreen() -> bool {
    web_sys::window()
        .and_then(|w| w.document())
        .and_then(|d| d.fullscreen_element())
        .is_some()
}

fn toggle_fullscreen() {
    let Some(d) = web_sys::window().and_then(|w| w.document()) else {
        return;
    };
    if d.fullscreen_element().is_some() {
        d.exit_fullscreen();
    } else if let Some(root) = d.document_element() {
        // Refused outside a touch or click: then nothing changes.
        let _ = root.request_fullscreen();
    }
}

/// A touch-sized button (44 px and more, as in the window); its place goes to `buttons`.
fn big_button(
    ui: &mut egui::Ui,
    label: &str,
    name: &'static str,
    buttons: &mut Vec<(&'static str, egui::Rect)>,
) -> bool {
    let r = ui.add(egui::Button::new(label).min_size(egui::vec2(64.0, 44.0)));
    buttons.push((name, r.rect));
    r.clicked()
}

impl Page {
    fn new(cc: &eframe::CreationContext<'_>) -> Self {
        apply_style(&cc.egui_ctx);
        if let Some(rs) = cc.wgpu_render_state.as_ref() {
            register_pipelines(&mut rs.renderer.write(), &rs.device, rs.target_format);
        }
        Self {
            showing: Showing::Live(Link::new()),
            state: None,
            night: false,
            picker: Picker::new(&cc.egui_ctx),
            panel: BoxPanel::new(),
            error: None,
            probe: Probe::new(),
        }
    }

    /// Opens a file the user gave (picked or dropped): a replay in the page, or an error
    /// on the screen, and whatever showed before goes on.
    fn open(&mut self, name: &str, bytes: Result<Arc<[u8]>, String>, now: f64) {
        match bytes.and_then(|b| LocalReplay::open(name, b)) {
            Ok(r) => {
                self.showing = Showing::Replay(Box::new(r));
                self.error = None;
            }
            Err(e) => self.error = Some((e, now + ERROR_SECS)),
        }
    }

    fn live_ui(
        &mut self,
        ui: &mut egui::Ui,
        now: f64,
        buttons: &mut Vec<(&'static str, egui::Rect)>,
    ) {
        let ctx = ui.ctx().clone();
        let Showing::Live(link) = &mut self.showing else {
            return;
        };
        if let Some(s) = link.poll(now, &ctx) {
            if let Some(age) = s.estimate_age_ms
                && s.sent_unix_ms > 0.0
            {
                let drawn = Probe::now_unix_ms();
                Probe::push(&self.probe.latency_ms, drawn - (s.sent_unix_ms - age));
            }
            self.state = Some((s, now));
        }
        let display = match &self.state {
            Some((s, at)) => s.display(now - at, self.night),
            // Nothing yet: ATT FAIL, never a horizon that looks good.
            None => State::of_display(&glass_display::ui::Display::at(0.0, 0.0, 0.0), [0.0; 3])
                .display(f64::INFINITY, self.night),
        };
        cockpit_ui(ui, &display);
        let stale = self
            .state
            .as_ref()
            .is_none_or(|(_, at)| now - at > STALE_SECS);
        let (text, color) = match (link.open, stale) {
            (true, false) => ("● LINK", egui::Color32::from_rgb(0, 200, 80)),
            (true, true) => ("● NO DATA", egui::Color32::from_rgb(255, 176, 0)),
            (false, _) => ("● NO LINK", egui::Color32::from_rgb(235, 20, 20)),
        };
        let r = ui.max_rect();
        // With adaptive noise, what the filter has made of the gyro, before the link.
        let note = self
            .state
            .as_ref()
            .filter(|_| !stale)
            .and_then(|(s, _)| glass_display::ui::noise_note(s.noise_scale));
        let text = match note {
            Some(n) => format!("{n}   {text}"),
            None => text.to_owned(),
        };
        ui.painter().text(
            r.right_bottom() + egui::vec2(-12.0, -10.0),
            egui::Align2::RIGHT_BOTTOM,
            text,
            egui::FontId::new(16.0, egui::FontFamily::Monospace),
            color,
        );
        // Night palette, a recording to replay in the page, the box's controls.
        let (mut open, mut panel) = (false, false);
        egui::Area::new(egui::Id::unique("page-controls"))
            .anchor(egui::Align2::LEFT_BOTTOM, egui::vec2(10.0, -10.0))
            .show(&ctx, |ui| {
                ui.horizontal(|ui| {
                    let night = if self.night { "DAY" } else { "NIGHT" };
                    if big_button(ui, night, "night", buttons) {
                        self.night = !self.night;
                    }
                    open = big_button(ui, "OPEN", "open", buttons);
                    panel = big_button(ui, "BOX", "box", buttons);
                });
            });
        if open {
            self.picker.open_dialog();
        }
        if panel {
            self.panel.toggle();
        }
        let controls = self.state.as_ref().and_then(|(s, _)| s.controls.as_ref());
        self.panel.ui(&ctx, controls, buttons);
    }

    /// The replay screen for one frame; what it drew (`None` once LIVE goes back to the box).
    fn replay_ui(
        &mut self,
        ui: &mut egui::Ui,
        now: f64,
        buttons: &mut Vec<(&'static str, egui::Rect)>,
    ) -> Option<ReplayView> {
        let ctx = ui.ctx().clone();
        let Showing::Replay(replay) = &mut self.showing else {
            return None;
        };
        for r in self.probe.controls.borrow_mut().drain(..) {
            replay.request(r);
        }
        replay.frame(now);
        let view = replay.view(self.night, fullscreen());
        for r in glass_display::ui::replay::replay_ui(ui, &view) {
            match r {
                ReplayRequest::ToggleNight => self.night = !self.night,
                ReplayRequest::ToggleFullscreen => toggle_fullscreen(),
                other => replay.request(other),
            }
        }
        // Back to the box, or another recording: the page's own corner.
        let (mut live, mut open) = (false, false);
        egui::Area::new(egui::Id::unique("replay-page-controls"))
            .anchor(egui::Align2::LEFT_TOP, egui::vec2(10.0, 10.0))
            .show(&ctx, |ui| {
                ui.horizontal(|ui| {
                    live = big_button(ui, "LIVE", "live", buttons);
                    open = big_button(ui, "OPEN", "open", buttons);
                });
            });
        if open {
            self.picker.open_dialog();
        }
        if live {
            self.showing = Showing::Live(Link::new());
            self.state = None;
            return None;
        }
        Some(view)
    }
}

impl eframe::App for Page {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        let now = ctx.input(|i| i.time);
        if let Some(cpu) = frame.info().cpu_usage {
            Probe::push(&self.probe.frame_ms, f64::from(cpu) * 1e3);
        }
        // A file dropped on the page is read like a picked one, then opened from the queue.
        for f in ctx.input_mut(|i| std::mem::take(&mut i.raw.dropped_files)) {
            self.picker.read_dropped(f, &ctx);
        }
        while let Some((name, bytes)) = self.picker.take() {
            self.open(&name, bytes, now);
        }
        let mut buttons = Vec::new();
        let replayed = if matches!(self.showing, Showing::Live(_)) {
            self.live_ui(ui, now, &mut buttons);
            // Controls sent while live have nothing to act on.
            self.probe.controls.borrow_mut().clear();
            None
        } else {
            self.replay_ui(ui, now, &mut buttons)
        };
        self.probe.buttons(&buttons);
        if self.error.as_ref().is_some_and(|(_, until)| now > *until) {
            self.error = None;
        }
        if let Some((e, _)) = &self.error {
            ui.painter().text(
                ui.max_rect().left_top() + egui::vec2(12.0, 64.0),
                egui::Align2::LEFT_TOP,
                e,
                egui::FontId::new(16.0, egui::FontFamily::Proportional),
                egui::Color32::from_rgb(255, 176, 0),
            );
        }
        self.probe.view(
            replayed.as_ref(),
            self.error.as_ref().map(|(e, _)| e.as_str()),
            &self.panel,
        );
        // Every frame of the screen, as an instrument does: a state is drawn on the first
        // frame after it arrives (a wake-up per message alone left it waiting ~50 ms in
        // Chromium), and staleness shows without a message.
        ctx.request_repaint();
    }
}
