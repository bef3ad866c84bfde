//! The page's app: the link to the box and the cockpit.

use eframe::wasm_bindgen::JsCast as _;
use glass_display::ui::{STALE_SECS, apply_style, cockpit_ui, register_pipelines};
use glass_display::wire::State;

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

struct Page {
    link: Link,
    /// The newest state and when it arrived (egui time, s).
    state: Option<(State, f64)>,
    night: bool,
    /// For the benchmark (`benches/page.py`): per new state drawn, the ms from the estimate
    /// to the frame that draws it, and each frame's CPU time, in `window.glassAhrs`.
    probe: Probe,
}

/// Figures the benchmark reads from the page: `window.glassAhrs.latencyMs` and
/// `window.glassAhrs.frameMs` (the newest 2000 of each).
struct Probe {
    latency_ms: js_sys::Array,
    frame_ms: js_sys::Array,
}

impl Probe {
    fn new() -> Self {
        let probe = Self {
            latency_ms: js_sys::Array::new(),
            frame_ms: js_sys::Array::new(),
        };
        let obj = js_sys::Object::new();
        let _ = js_sys::Reflect::set(&obj, &"latencyMs".into(), &probe.latency_ms);
        let _ = js_sys::Reflect::set(&obj, &"frameMs".into(), &probe.frame_ms);
        if let Some(w) = web_sys::window() {
            let _ = js_sys::Reflect::set(&w, &"glassAhrs".into(), &obj);
        }
        probe
    }

    fn push(list: &js_sys::Array, v: f64) {
        if list.length() >= 2000 {
            list.shift();
        }
        list.push(&v.into());
    }

    /// The wall clock as the page sees it, ms since the epoch (`Date.now()`: the clock the
    /// box's `SystemTime` reads; `performance.timeOrigin + now()` can stand tens of ms
    /// apart from it).
    fn now_unix_ms() -> f64 {
        js_sys::Date::now()
    }
}

impl Page {
    fn new(cc: &eframe::CreationContext<'_>) -> Self {
        apply_style(&cc.egui_ctx);
        if let Some(rs) = cc.wgpu_render_state.as_ref() {
            register_pipelines(&mut rs.renderer.write(), &rs.device, rs.target_format);
        }
        Self {
            link: Link::new(),
            state: None,
            night: false,
            probe: Probe::new(),
        }
    }
}

impl eframe::App for Page {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        let now = ctx.input(|i| i.time);
        if let Some(cpu) = frame.info().cpu_usage {
            Probe::push(&self.probe.frame_ms, f64::from(cpu) * 1e3);
        }
        if let Some(s) = self.link.poll(now, &ctx) {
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
        let (text, color) = match (self.link.open, stale) {
            (true, false) => ("● LINK", egui::Color32::from_rgb(0, 200, 80)),
            (true, true) => ("● NO DATA", egui::Color32::from_rgb(255, 176, 0)),
            (false, _) => ("● NO LINK", egui::Color32::from_rgb(235, 20, 20)),
        };
        let r = ui.max_rect();
        ui.painter().text(
            r.right_bottom() + egui::vec2(-12.0, -10.0),
            egui::Align2::RIGHT_BOTTOM,
            text,
            egui::FontId::new(16.0, egui::FontFamily::Monospace),
            color,
        );
        // Night palette: one touch-sized button (44 px and more, as in the window).
        egui::Area::new(egui::Id::unique("page-controls"))
            .anchor(egui::Align2::LEFT_BOTTOM, egui::vec2(10.0, -10.0))
            .show(&ctx, |ui| {
                let label = if self.night { "DAY" } else { "NIGHT" };
                if ui
                    .add(egui::Button::new(label).min_size(egui::vec2(64.0, 44.0)))
                    .clicked()
                {
                    self.night = !self.night;
                }
            });
        // Every frame of the screen, as an instrument does: a state is drawn on the first
        // frame after it arrives (a wake-up per message alone left it waiting ~50 ms in
        // Chromium), and staleness shows without a message.
        ctx.request_repaint();
    }
}
