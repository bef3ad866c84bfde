//! Replay in the browser, with nothing installed: a recording the user opens (the file
//! picker or a file dropped on the page) is fused here, in WebAssembly, by the same
//! playback as the desktop window ([`glass_format::replay::Playback`]), and drawn by the
//! same replay screen ([`glass_display::ui::replay::replay_ui`]).

use eframe::wasm_bindgen::JsCast as _;
use eframe::wasm_bindgen::closure::Closure;
use glass_core::FilterOptions;
use glass_display::ui::replay::{ReplayRequest, ReplayView};
use glass_format::replay::{BytesSource, Control, Playback, Replay};
use std::cell::RefCell;
use std::path::Path;
use std::rc::Rc;
use std::sync::Arc;

/// The longest step of real time one frame may play, s: a tab the browser stopped drawing
/// (hidden, asleep) goes on where it was instead of jumping ahead.
const MAX_FRAME_SECS: f64 = 0.25;

/// A recording playing in the page.
pub struct LocalReplay {
    playback: Playback<BytesSource>,
    name: String,
    last_frame: Option<f64>,
}

impl LocalReplay {
    /// Reads and fuses `bytes` (one pass, for the seek checkpoints) with the default filter
    /// options, as the desktop window does.
    ///
    /// # Errors
    /// A sentence naming the file when it holds no recording or the recording no gain.
    pub fn open(name: &str, bytes: Arc<[u8]>) -> Result<Self, String> {
        let replay = Replay::from_bytes(Path::new(name), bytes, |p| {
            FilterOptions::default().config(p)
        })
        .map_err(|e| e.to_string())?;
        if replay.span_ns().is_none() {
            let why = replay.warnings().first().cloned();
            return Err(why.unwrap_or_else(|| format!("{name}: no messages in it")));
        }
        let playback = Playback::new(replay).map_err(|e| e.to_string())?;
        Ok(Self {
            playback,
            name: name.to_owned(),
            last_frame: None,
        })
    }

    /// Plays on by the real time since the last frame (`now`, s).
    pub fn frame(&mut self, now: f64) {
        let dt = self
            .last_frame
            .map_or(0.0, |t| (now - t).clamp(0.0, MAX_FRAME_SECS));
        self.last_frame = Some(now);
        self.playback.advance(dt);
    }

    /// Carries out what the replay screen asked for (night and full screen are the page's).
    pub fn request(&mut self, r: ReplayRequest) {
        let c = match r {
            ReplayRequest::Play => Control::Play,
            ReplayRequest::Pause => Control::Pause,
            ReplayRequest::Speed(s) => Control::Speed(s),
            ReplayRequest::Seek(t) => Control::Seek(t),
            ReplayRequest::GpsOff(off) => Control::GpsOff(off),
            ReplayRequest::ToggleNight | ReplayRequest::ToggleFullscreen => return,
        };
        self.playback.control(c);
    }

    /// What the replay screen shows now.
    #[must_use]
    pub fn view(&self, night: bool, fullscreen: bool) -> ReplayView {
        let snap = self.playback.snapshot();
        ReplayView {
            name: self.name.clone(),
            estimate: snap.estimate,
            gyro_age_secs: snap.gyro_age_secs(),
            accel: snap.accel_within(glass_display::ui::STALE_SECS),
            nav: glass_display::ui::nav::Nav::of_latest(snap.fix.as_ref(), snap.playhead_ns),
            counters: snap.counters,
            warning: snap.warnings.last().cloned(),
            failed: snap.failed.clone(),
            playing: snap.playing,
            speed: snap.speed,
            gps_off: snap.gps_off,
            position_secs: snap.position_secs(),
            length_secs: snap.length_secs(),
            night,
            fullscreen,
        }
    }
}

/// A file the user gave the page: its name and bytes, or why they could not be read.
pub type Opened = (String, Result<Arc<[u8]>, String>);

/// The page's file picker: the `<input type="file" id="open-file">` of index.html, opened
/// by the page's OPEN button; each file picked is read into memory and waits in a queue
/// for the next frame.
pub struct Picker {
    input: Option<web_sys::HtmlInputElement>,
    opened: Rc<RefCell<Vec<Opened>>>,
    _on_change: Option<Closure<dyn FnMut()>>,
}

impl Picker {
    /// Listens to the page's file input; `ctx` is woken when a file has been read.
    pub fn new(ctx: &egui::Context) -> Self {
        let opened = Rc::new(RefCell::new(Vec::new()));
        let input = web_sys::window()
            .and_then(|w| w.document())
            .and_then(|d| d.get_element_by_id("open-file"))
            .and_then(|e| e.dyn_into::<web_sys::HtmlInputElement>().ok());
        let on_change = input.as_ref().map(|input| {
            let (input2, queue, ctx) = (input.clone(), Rc::clone(&opened), ctx.clone());
            let f = Closure::<dyn FnMut()>::new(move || {
                let Some(files) = input2.files() else {
                    return;
                };
                for i in 0..files.length() {
                    if let Some(file) = files.get(i) {
                        read_file(&file, Rc::clone(&queue), ctx.clone());
                    }
                }
                // The same file picked again is a change too.
                input2.set_value("");
            });
            input.set_onchange(Some(f.as_ref().unchecked_ref()));
            f
        });
        Self {
            input,
            opened,
            _on_change: on_change,
        }
    }

    /// Opens the browser's file dialog (in answer to a touch or click).
    pub fn open_dialog(&self) {
        if let Some(i) = &self.input {
            i.click();
        }
    }

    /// Reads a file dropped on the page into the same queue.
    pub fn read_dropped(&self, file: egui::DroppedFileHandle, ctx: &egui::Context) {
        let (queue, ctx) = (Rc::clone(&self.opened), ctx.clone());
        wasm_bindgen_futures::spawn_local(async move {
            let name = file.path().file_name().map_or_else(
                || "dropped file".to_owned(),
                |n| n.to_string_lossy().into_owned(),
            );
            let bytes = file
                .bytes_async()
                .await
                .map(Arc::<[u8]>::from)
                .map_err(|e| format!("{name}: the browser could not read it: {e}"));
            queue.borrow_mut().push((name, bytes));
            ctx.request_repaint();
        });
    }

    /// The next file read, if any.
    pub fn take(&self) -> Option<Opened> {
        let mut q = self.opened.borrow_mut();
        (!q.is_empty()).then(|| q.remove(0))
    }
}

fn read_file(file: &web_sys::File, queue: Rc<RefCell<Vec<Opened>>>, ctx: egui::Context) {
    let name = file.name();
    let promise = file.array_buffer();
    wasm_bindgen_futures::spawn_local(async move {
        let bytes = wasm_bindgen_futures::JsFuture::from(promise)
            .await
            .map(|buf| Arc::<[u8]>::from(js_sys::Uint8Array::new(&buf).to_vec()))
            .map_err(|e| format!("{name}: the browser could not read it: {e:?}"));
        queue.borrow_mut().push((name, bytes));
        ctx.request_repaint();
    });
}
