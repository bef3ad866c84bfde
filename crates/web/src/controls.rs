//! The controls that change the box from the page — `level` on the ground, start and stop
//! recording — behind the pairing code the box prints on its console and shows in its
//! window. Without the code the page is read-only; the box checks the code on every
//! request (`POST /api/…` with `X-Pairing-Code`, docs/display.md) and says what it did in
//! the state stream ([`BoxControls`]).

use eframe::wasm_bindgen::JsCast as _;
use glass_display::wire::BoxControls;
use std::cell::RefCell;
use std::rc::Rc;

/// Where the page keeps the code between visits (the tablet's own storage).
const STORAGE_KEY: &str = "glassAhrsPairingCode";

/// A request to the box.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Action {
    Pair,
    Level,
    RecordStart,
    RecordStop,
}

impl Action {
    fn path(self) -> &'static str {
        match self {
            Self::Pair => "/api/pair",
            Self::Level => "/api/level",
            Self::RecordStart => "/api/record/start",
            Self::RecordStop => "/api/record/stop",
        }
    }
}

/// The box's answer: the action, the HTTP status (0: no answer) and its sentence.
type Reply = (Action, u16, String, String);

/// The box panel: a BOX button that opens it; in it the code, or once paired the controls.
pub struct BoxPanel {
    open: bool,
    typed: String,
    code: Option<String>,
    replies: Rc<RefCell<Vec<Reply>>>,
    in_flight: bool,
    note: Option<String>,
    focus_code: bool,
}

fn storage() -> Option<web_sys::Storage> {
    web_sys::window().and_then(|w| w.local_storage().ok().flatten())
}

impl BoxPanel {
    /// Closed, with the code kept from an earlier visit (checked by the box on first use).
    pub fn new() -> Self {
        let code = storage().and_then(|s| s.get_item(STORAGE_KEY).ok().flatten());
        Self {
            open: false,
            typed: String::new(),
            code,
            replies: Rc::new(RefCell::new(Vec::new())),
            in_flight: false,
            note: None,
            focus_code: false,
        }
    }

    /// Paired: a code the box has not refused.
    pub fn paired(&self) -> bool {
        self.code.is_some()
    }

    /// What the box last answered, in a sentence.
    pub fn note(&self) -> Option<&str> {
        self.note.as_deref()
    }

    /// Opens or closes the panel.
    pub fn toggle(&mut self) {
        self.open = !self.open;
        self.focus_code = self.open;
    }

    fn send(&mut self, action: Action, code: String, ctx: &egui::Context) {
        self.in_flight = true;
        let (queue, ctx) = (Rc::clone(&self.replies), ctx.clone());
        wasm_bindgen_futures::spawn_local(async move {
            let (status, text) = post(action.path(), &code).await;
            queue.borrow_mut().push((action, status, text, code));
            ctx.request_repaint();
        });
    }

    fn take_replies(&mut self) {
        let replies: Vec<Reply> = self.replies.borrow_mut().drain(..).collect();
        for (action, status, text, code) in replies {
            self.in_flight = false;
            self.note = Some(match status {
                202 | 204 => {
                    if action == Action::Pair {
                        if let Some(s) = storage() {
                            let _ = s.set_item(STORAGE_KEY, &code);
                        }
                        self.code = Some(code);
                        self.typed.clear();
                        "paired: the controls below change the box".to_owned()
                    } else if text.is_empty() {
                        "sent".to_owned()
                    } else {
                        text
                    }
                }
                403 => {
                    // The code is wrong (or the box restarted with a new one): ask again,
                    // in an empty field with the keyboard up.
                    self.code = None;
                    self.typed.clear();
                    self.focus_code = true;
                    if let Some(s) = storage() {
                        let _ = s.remove_item(STORAGE_KEY);
                    }
                    "wrong pairing code: type the one the box shows".to_owned()
                }
                429 => "too many wrong codes: wait a minute and try again".to_owned(),
                0 => format!("no answer from the box: {text}"),
                _ if text.is_empty() => format!("the box answered {status}"),
                _ => text,
            });
        }
    }

    /// The panel for one frame (when open), over the cockpit. `controls` is what the box
    /// streams (`None`: a box replaying a recording, which has nothing to change). Each
    /// button's centre goes to `buttons` for the page's probe.
    pub fn ui(
        &mut self,
        ctx: &egui::Context,
        controls: Option<&BoxControls>,
        buttons: &mut Vec<(&'static str, egui::Rect)>,
    ) {
        self.take_replies();
        if !self.open {
            return;
        }
        let big = egui::vec2(140.0, 44.0);
        egui::Area::new(egui::Id::unique("box-panel"))
            .anchor(egui::Align2::CENTER_CENTER, egui::vec2(0.0, 0.0))
            .show(ctx, |ui| {
                egui::Frame::popup(ui.style()).show(ui, |ui| {
                    ui.set_max_width(420.0);
                    ui.heading("The box");
                    match (controls, &self.code) {
                        (None, _) => {
                            ui.label("This box replays a recording: nothing to change.");
                        }
                        (Some(_), None) => {
                            ui.label("Pairing code (shown on the box's console and window):");
                            ui.horizontal(|ui| {
                                let edit = ui.add(
                                    egui::TextEdit::singleline(&mut self.typed)
                                        .char_limit(6)
                                        .desired_width(120.0)
                                        .font(egui::TextStyle::Heading),
                                );
                                if self.focus_code {
                                    edit.request_focus();
                                    self.focus_code = false;
                                }
                                self.typed.retain(|c| c.is_ascii_digit());
                                let enter = edit.lost_focus()
                                    && ui.input(|i| i.key_pressed(egui::Key::Enter));
                                let pair = ui.add_enabled(
                                    !self.in_flight && self.typed.len() == 6,
                                    egui::Button::new("PAIR").min_size(big),
                                );
                                buttons.push(("pair", pair.rect));
                                if (pair.clicked() || enter) && self.typed.len() == 6 {
                                    let code = self.typed.clone();
                                    self.send(Action::Pair, code, ctx);
                                }
                            });
                        }
                        (Some(c), Some(code)) => {
                            let code = code.clone();
                            ui.horizontal(|ui| {
                                let level = ui.add_enabled(
                                    !self.in_flight && !c.level_running,
                                    egui::Button::new("LEVEL").min_size(big),
                                );
                                buttons.push(("level", level.rect));
                                if level.clicked() {
                                    self.send(Action::Level, code.clone(), ctx);
                                }
                                let (label, action, name) = if c.recording.is_some() {
                                    ("STOP REC", Action::RecordStop, "recordStop")
                                } else {
                                    ("RECORD", Action::RecordStart, "recordStart")
                                };
                                let rec = ui.add_enabled(
                                    !self.in_flight,
                                    egui::Button::new(label).min_size(big),
                                );
                                buttons.push((name, rec.rect));
                                if rec.clicked() {
                                    self.send(action, code.clone(), ctx);
                                }
                            });
                            ui.label("LEVEL: on the ground, at rest, hold still for 30 s.");
                            let rec = c
                                .recording
                                .as_ref()
                                .map_or("not recording".to_owned(), |f| format!("recording {f}"));
                            ui.label(rec);
                            for line in [&c.record_note, &c.level].into_iter().flatten() {
                                ui.label(line);
                            }
                        }
                    }
                    if let Some(n) = &self.note {
                        ui.colored_label(egui::Color32::from_rgb(255, 176, 0), n);
                    }
                    let close = ui.add(egui::Button::new("CLOSE").min_size(big));
                    buttons.push(("close", close.rect));
                    if close.clicked() {
                        self.open = false;
                    }
                });
            });
    }
}

/// `POST path` with the code; the status (0 when no answer came) and the body's text.
async fn post(path: &str, code: &str) -> (u16, String) {
    use wasm_bindgen_futures::JsFuture;
    let fail = |e: wasm_bindgen::JsValue| (0, format!("{e:?}"));
    let Some(window) = web_sys::window() else {
        return (0, "no window".to_owned());
    };
    let init = web_sys::RequestInit::new();
    init.set_method("POST");
    let headers = match web_sys::Headers::new() {
        Ok(h) => h,
        Err(e) => return fail(e),
    };
    if let Err(e) = headers.set("X-Pairing-Code", code) {
        return fail(e);
    }
    init.set_headers(&headers);
    let request = match web_sys::Request::new_with_str_and_init(path, &init) {
        Ok(r) => r,
        Err(e) => return fail(e),
    };
    let response = match JsFuture::from(window.fetch_with_request(&request)).await {
        Ok(r) => r,
        Err(e) => return fail(e),
    };
    let Ok(response) = response.dyn_into::<web_sys::Response>() else {
        return (0, "not a response".to_owned());
    };
    let status = response.status();
    let text = match response.text() {
        Ok(p) => JsFuture::from(p)
            .await
            .ok()
            .and_then(|t| t.as_string())
            .unwrap_or_default(),
        Err(_) => String::new(),
    };
    (status, text.trim().to_owned())
}
