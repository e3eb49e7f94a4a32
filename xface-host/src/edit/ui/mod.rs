//! The desktop editor, `xface edit`: egui (through eframe on wgpu), with the face drawn by the
//! project's own renderer.
//!
//! Everything it changes goes through [`EditSession`] and the [`super::ops`] functions,
//! so the headless `xface fdp` commands and the tests see the same behaviour. The UI keeps no
//! state of the config of its own: each frame shows the session's config, and a widget's edit
//! becomes one session step.

mod panels;
pub mod viewport;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use eframe::egui;
use glam::Vec3;

use crate::animation::fap_stream::{Sampling, open_fap};
use crate::animation::lipsync::LipSyncOptions;
use crate::animation::sampling::Sampler;
use crate::animation::speech::anim_timeline;
use crate::animation::{AnimationSource, context_of};
use crate::config::{ConfigFile, FaceConfig, FapuConfig, PartRole};
use crate::face::{Face, LoadOptions, Pose, load_face};
use crate::mpeg4::{Fapu, FeaturePointId};
use crate::plugin_api::SourceError;
use crate::plugin_api::{FapFrame, FapId};
use crate::plugins::Registry;

use super::ops;
use super::session::{EditSession, SessionError};
use viewport::{Viewport, hit_triangle};

/// What a click in the 3D view does.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Tool {
    /// Places the selected feature point on the vertex clicked.
    Assign,
    /// Adds the vertices under the brush to the selected zone.
    PaintIn,
    /// Takes them out.
    PaintOut,
    /// Nothing (only turning the view).
    Look,
}

/// The side panel's page.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Page {
    /// Feature point, its placement and zone.
    Point,
    /// Regions, deformers, influences.
    Regions,
    /// FAPU.
    Fapu,
    /// FAP sliders and playback.
    Preview,
    /// Morph targets.
    Morphs,
    /// Files: open, save as, .fdp.
    Files,
}

/// A question the editor waits on.
#[derive(Clone, PartialEq, Debug)]
enum Confirm {
    /// Quit with unsaved changes?
    Quit,
    /// Save over a file whose comments the rewrite drops?
    DropComments(String),
    /// Leave the edits unsaved to open another file?
    Replace(PathBuf),
}

/// The live preview: the face the config describes, loaded through the real pipeline.
struct Preview {
    face: Option<Face>,
    built_for: Option<FaceConfig>,
    problems: Vec<String>,
    pose: Pose,
    bind_ms: f64,
}

/// An animation playing through the preview.
struct Playback {
    sampler: Sampler,
    started: Instant,
    name: String,
}

/// The editor.
pub struct EditorApp {
    session: EditSession,
    registry: Registry,
    display: Face,
    viewport: Viewport,
    preview: Preview,
    /// The page of the side panel.
    pub page: Page,
    /// What a click does.
    pub tool: Tool,
    /// The feature point being worked on.
    pub selected: Option<FeaturePointId>,
    /// The part points are placed on.
    pub part: String,
    /// The region the zone tools work in.
    pub region: String,
    /// Place the twin too when assigning.
    pub mirror_on_assign: bool,
    /// Distance for the zone buttons, in mesh units.
    pub zone_distance: f32,
    /// Brush radius for painting, in mesh units.
    pub brush: f32,
    /// FAP slider values, by FAP number.
    pub sliders: BTreeMap<u32, f32>,
    /// Colour every region's zones (else the selected region's).
    pub show_all_zones: bool,
    typed_fapu: Fapu,
    path_field: String,
    anim_field: String,
    morph_name: String,
    morph_category: crate::config::MorphCategory,
    morph_file: String,
    /// Texts of the deformer-parameter fields, by (region, deformer, parameter).
    params_text: BTreeMap<(String, String, String), String>,
    playback: Option<Playback>,
    confirm: Option<Confirm>,
    status: String,
    needs_render: bool,
    image_rect: Option<egui::Rect>,
    last_pose_key: Option<Vec<u32>>,
    quit_confirmed: bool,
}

impl EditorApp {
    /// An editor on `session`, with the deformers of `registry`.
    pub fn new(session: EditSession, registry: Registry) -> Result<EditorApp, SessionError> {
        let display = display_face(session.file(), &registry)?;
        let viewport = Viewport::new(&display);
        let part = skin_part(session.config(), &display);
        let zone_distance = 0.1 * display.size();
        let pose = display.rest_pose();
        let typed_fapu = match &session.config().fapu {
            FapuConfig::Explicit(fapu) => *fapu,
            FapuConfig::Computed => {
                ops::estimate_fapu(session.config(), session.meshes()).or(Fapu {
                    es0: 1.0,
                    irisd0: 1.0,
                    ens0: 1.0,
                    mns0: 1.0,
                    mw0: 1.0,
                })
            }
        };
        let mut app = EditorApp {
            path_field: session.path().display().to_string(),
            session,
            registry,
            display,
            viewport,
            preview: Preview {
                face: None,
                built_for: None,
                problems: Vec::new(),
                pose,
                bind_ms: 0.0,
            },
            page: Page::Point,
            tool: Tool::Assign,
            selected: "2.1".parse().ok(),
            part,
            region: "mouth".to_owned(),
            mirror_on_assign: true,
            zone_distance,
            brush: 0.5 * zone_distance,
            sliders: BTreeMap::new(),
            show_all_zones: true,
            typed_fapu,
            anim_field: String::new(),
            morph_name: String::new(),
            morph_category: crate::config::MorphCategory::Viseme,
            morph_file: String::new(),
            params_text: BTreeMap::new(),
            playback: None,
            confirm: None,
            status: String::new(),
            needs_render: true,
            image_rect: None,
            last_pose_key: None,
            quit_confirmed: false,
        };
        app.select_point(app.selected);
        Ok(app)
    }

    /// The session being edited.
    pub fn session(&self) -> &EditSession {
        &self.session
    }

    /// The last message shown in the status bar.
    pub fn status(&self) -> &str {
        &self.status
    }

    /// The pose the view shows now (the preview's, or the rest mesh's).
    pub fn pose(&self) -> &Pose {
        &self.preview.pose
    }

    /// The view's last picture (RGBA8, `viewport::IMAGE_SIZE` square).
    pub fn picture(&self) -> &[u8] {
        &self.viewport.pixels
    }

    /// Why the preview does not load, if it does not.
    pub fn preview_problems(&self) -> &[String] {
        &self.preview.problems
    }

    /// True when the preview face loaded.
    pub fn preview_loaded(&self) -> bool {
        self.preview.face.is_some()
    }

    fn select_point(&mut self, point: Option<FeaturePointId>) {
        self.selected = point;
        if let Some(point) = point {
            let regions = ops::regions_of(self.session.config(), point);
            self.region = regions.into_iter().next().unwrap_or_else(|| {
                ops::region_for(self.session.config(), self.session.meshes(), point)
                    .unwrap_or_else(|_| ops::default_region_name(point).to_owned())
            });
        }
    }

    /// Shows the whole editor in `ui` (the window's root).
    pub fn show(&mut self, ui: &mut egui::Ui) {
        self.handle_keys(ui.ctx());
        self.update_preview();
        egui::Panel::top("files").show(ui, |ui| self.top_bar(ui));
        egui::Panel::bottom("status").show(ui, |ui| {
            ui.horizontal(|ui| {
                ui.label(&self.status);
            });
        });
        egui::Panel::left("points")
            .default_size(230.0)
            .show(ui, |ui| self.point_list(ui));
        egui::Panel::right("tools")
            .default_size(380.0)
            .size_range(300.0..=480.0)
            .show(ui, |ui| self.side_panel(ui));
        egui::CentralPanel::default().show(ui, |ui| self.view(ui));
        self.confirm_dialog(ui.ctx());
    }

    fn handle_keys(&mut self, ctx: &egui::Context) {
        let (undo, redo) = ctx.input_mut(|i| {
            let redo = i.consume_key(
                egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
                egui::Key::Z,
            ) || i.consume_key(egui::Modifiers::COMMAND, egui::Key::Y);
            let undo = i.consume_key(egui::Modifiers::COMMAND, egui::Key::Z);
            (undo, redo)
        });
        if undo {
            self.undo();
        }
        if redo {
            self.redo();
        }
        if ctx.input(|i| i.viewport().close_requested())
            && self.session.is_dirty()
            && !self.quit_confirmed
        {
            ctx.send_viewport_cmd(egui::ViewportCommand::CancelClose);
            self.confirm = Some(Confirm::Quit);
        }
    }

    /// Undoes the last edit, saying which.
    pub(crate) fn undo(&mut self) {
        self.status = match self.session.undo() {
            Some(label) => format!("undid: {label}"),
            None => "nothing to undo".to_owned(),
        };
    }

    /// Redoes the last undone edit.
    pub(crate) fn redo(&mut self) {
        self.status = match self.session.redo() {
            Some(label) => format!("redid: {label}"),
            None => "nothing to redo".to_owned(),
        };
    }

    /// Runs an edit through the session and reports it in the status bar.
    fn edit<T>(
        &mut self,
        label: &str,
        edit: impl FnOnce(&mut FaceConfig, &crate::config::FaceCheck) -> Result<T, ops::EditError>,
    ) -> Option<T> {
        match self.session.apply(label, edit) {
            Ok(value) => {
                self.status = label.to_owned();
                Some(value)
            }
            Err(e) => {
                self.status = format!("{label}: {e}");
                None
            }
        }
    }

    /// Saves over the config's file (asking first if that drops comments).
    pub(crate) fn save(&mut self, drop_comments: bool) {
        match self.session.save(drop_comments) {
            Ok(path) => self.status = format!("saved {}", path.display()),
            Err(SessionError::WouldDropComments { .. }) => {
                self.confirm = Some(Confirm::DropComments(
                    self.session.path().display().to_string(),
                ));
            }
            Err(e) => self.status = e.to_string(),
        }
    }

    /// Rebuilds the preview face when the config changed; deforms it for the sliders or the
    /// animation playing.
    fn update_preview(&mut self) {
        if self.preview.built_for.as_ref() != Some(self.session.config()) {
            let started = Instant::now();
            let file = ConfigFile::from_config(self.session.config().clone(), self.session.path());
            let (check, face) = load_face(&file, &self.registry, &LoadOptions::default());
            self.preview.bind_ms = started.elapsed().as_secs_f64() * 1e3;
            self.preview.problems = check.problems.iter().map(ToString::to_string).collect();
            self.preview.face = face;
            self.preview.built_for = Some(self.session.config().clone());
            self.needs_render = true;
            self.last_pose_key = None;
        }
        let key = self.pose_key();
        if self.playback.is_none() && self.last_pose_key.as_ref() == Some(&key) {
            return;
        }
        self.last_pose_key = Some(key);
        self.needs_render = true;
        let Some(face) = &self.preview.face else {
            self.preview.pose = self.display.rest_pose();
            return;
        };
        if self.preview.pose.positions.len() != face.vertex_count() {
            self.preview.pose = face.rest_pose();
        }
        match &mut self.playback {
            Some(playback) => {
                let time = playback.started.elapsed().as_secs_f64();
                if time > playback.sampler.timing().duration() {
                    self.status = format!("played {}", playback.name);
                    self.playback = None;
                    face.deform(&slider_frame(&self.sliders), &mut self.preview.pose);
                } else {
                    match playback.sampler.deform(time, face, &mut self.preview.pose) {
                        Ok(()) => {}
                        Err(e) => {
                            self.status = format!("{}: {e}", playback.name);
                            self.playback = None;
                        }
                    }
                }
            }
            None => face.deform(&slider_frame(&self.sliders), &mut self.preview.pose),
        }
    }

    /// What the pose depends on besides the config: the slider values, bit for bit.
    fn pose_key(&self) -> Vec<u32> {
        self.sliders
            .iter()
            .flat_map(|(&f, &v)| [f, v.to_bits()])
            .collect()
    }

    /// Starts playing a FAP file or an `.anim` script through the preview.
    pub(crate) fn play_file(&mut self, file: &str) {
        let source: Result<Box<dyn AnimationSource>, SourceError> = if file.ends_with(".anim") {
            let context = context_of(self.session.config());
            anim_timeline(Path::new(file), &context, LipSyncOptions::default())
                .map(|t| Box::new(t) as Box<dyn AnimationSource>)
        } else {
            open_fap(file, Sampling::Linear)
        };
        let sampler = source
            .map_err(|e| e.to_string())
            .and_then(|source| Sampler::of(source, None, None).map_err(|e| e.to_string()));
        match sampler {
            Ok(sampler) => {
                self.playback = Some(Playback {
                    sampler,
                    started: Instant::now(),
                    name: file.to_owned(),
                });
                self.status = format!("playing {file}");
            }
            Err(e) => self.status = format!("cannot play {file}: {e}"),
        }
    }

    fn view(&mut self, ui: &mut egui::Ui) {
        let (response, image_rect) = self.viewport.show(ui);
        self.image_rect = Some(image_rect);
        let mut moved = false;
        let shift = ui.input(|i| i.modifiers.shift);
        if response.dragged_by(egui::PointerButton::Secondary)
            || (response.dragged_by(egui::PointerButton::Primary) && shift)
        {
            self.viewport
                .orbit
                .pan(response.drag_delta(), image_rect.height());
            moved = true;
        } else if response.dragged_by(egui::PointerButton::Primary)
            && matches!(self.tool, Tool::Assign | Tool::Look)
        {
            self.viewport.orbit.rotate(response.drag_delta());
            moved = true;
        } else if response.dragged_by(egui::PointerButton::Primary)
            && let Some(at) = response.interact_pointer_pos()
        {
            self.click_at(at, image_rect);
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                self.viewport.orbit.zoom(scroll);
                moved = true;
            }
        }
        if response.clicked()
            && let Some(at) = response.interact_pointer_pos()
        {
            self.click_at(at, image_rect);
        }
        if moved {
            self.needs_render = true;
        }
        if self.needs_render || self.playback.is_some() {
            let colors = self.zone_colors();
            self.viewport.render(ui.ctx(), &self.preview.pose, &colors);
            self.needs_render = false;
        }
        self.draw_markers(ui, image_rect);
        if self.playback.is_some() {
            ui.ctx().request_repaint();
        }
    }

    /// Where vertex `vertex` of `part` is drawn in the window now (points, from the top left),
    /// as of the last frame shown.
    pub fn vertex_on_screen(&self, part: &str, vertex: u32) -> Option<egui::Pos2> {
        let (mesh_index, _, found) = self.session.meshes().part_mesh(part)?;
        let global = *found.vertices.get(vertex as usize)? as usize;
        let v = self.display.mesh_range(mesh_index).start + global;
        let position = *self.drawn_positions().get(v)?;
        self.viewport.project(position, self.image_rect?)
    }

    /// Face-space positions as drawn (the head's turn baked in).
    fn drawn_positions(&self) -> Vec<Vec3> {
        let positions = match &self.preview.face {
            Some(face) if self.preview.pose.head.is_some() => {
                face.world_positions(&self.preview.pose)
            }
            _ => self.preview.pose.positions.clone(),
        };
        positions.into_iter().map(Vec3::from).collect()
    }

    /// The vertex of the chosen part under a point of the image: the hit triangle's corner
    /// nearest the hit.
    pub(crate) fn pick(&self, at: egui::Pos2, image_rect: egui::Rect) -> Option<u32> {
        let (origin, direction) = self.viewport.ray(at, image_rect)?;
        let (mesh_index, _, part) = self.session.meshes().part_mesh(&self.part)?;
        let offset = self.display.mesh_range(mesh_index).start as u32;
        let positions = self.drawn_positions();
        let face_triangle = |t: &[u32; 3]| t.map(|l| offset + part.vertices[l as usize]);
        let (hit, t) = hit_triangle(
            origin,
            direction,
            &positions,
            part.triangles.iter().map(face_triangle),
        )?;
        let point = origin + t * direction;
        let corners = part.triangles[hit];
        corners.into_iter().min_by(|&a, &b| {
            let da = positions[(offset + part.vertices[a as usize]) as usize].distance(point);
            let db = positions[(offset + part.vertices[b as usize]) as usize].distance(point);
            da.total_cmp(&db)
        })
    }

    /// A click (or a drag step) in the view at `at`, through the current tool.
    pub(crate) fn click_at(&mut self, at: egui::Pos2, image_rect: egui::Rect) {
        if self.tool == Tool::Look {
            return;
        }
        let Some(vertex) = self.pick(at, image_rect) else {
            self.status = "no vertex of the part there".to_owned();
            return;
        };
        match self.tool {
            Tool::Assign => self.assign_selected(vertex),
            Tool::PaintIn | Tool::PaintOut => self.paint(vertex),
            Tool::Look => {}
        }
    }

    /// Places the selected point on `vertex` of the chosen part (and its twin, when mirroring).
    pub(crate) fn assign_selected(&mut self, vertex: u32) {
        let Some(point) = self.selected else {
            self.status = "select a feature point first".to_owned();
            return;
        };
        let part = self.part.clone();
        let mirror = self.mirror_on_assign && point.twin().is_some();
        let label = format!("place {point} on {part} vertex {vertex}");
        self.edit(&label, |config, meshes| {
            ops::assign_point(config, meshes, point, &part, vertex)?;
            if mirror {
                ops::mirror_point(config, meshes, point)?;
            }
            Ok(())
        });
    }

    fn paint(&mut self, vertex: u32) {
        let Some(point) = self.selected else {
            return;
        };
        let Some((_, mesh, part)) = self.session.meshes().part_mesh(&self.part) else {
            return;
        };
        let brush = part.within_radius(mesh, vertex, self.brush);
        let add = self.tool == Tool::PaintIn;
        let region = self.region.clone();
        let label = format!(
            "paint {} zone of {point} in {region}",
            if add { "into" } else { "out of" }
        );
        self.edit(&label, |config, meshes| {
            ops::paint_zone(config, meshes, &region, point, &brush, add)
        });
    }

    /// Colours for every face vertex: grey, each zone in its own hue (the selected point's
    /// brightest), the rest of the face darker.
    fn zone_colors(&self) -> Vec<[f32; 3]> {
        let mut colors = vec![[0.55, 0.55, 0.57]; self.display.vertex_count()];
        let config = self.session.config();
        let meshes = self.session.meshes();
        for (r, region) in config.regions.iter().enumerate() {
            if !self.show_all_zones && region.name != self.region {
                continue;
            }
            let Some((mesh_index, _, part)) = meshes.part_mesh(&region.part) else {
                continue;
            };
            let offset = self.display.mesh_range(mesh_index).start;
            for (p, zone_point) in region.points.iter().enumerate() {
                let Ok(point) = zone_point.point.parse::<FeaturePointId>() else {
                    continue;
                };
                let selected = Some(point) == self.selected && region.name == self.region;
                let hue = ((r * 7 + p * 3) % 12) as f32 / 12.0;
                let color = if selected {
                    [1.0, 0.45, 0.05]
                } else {
                    hue_color(hue)
                };
                let Ok(vertices) = ops::zone_vertices(config, meshes, &region.name, point) else {
                    continue;
                };
                for v in vertices {
                    if let Some(&global) = part.vertices.get(v as usize)
                        && let Some(c) = colors.get_mut(offset + global as usize)
                    {
                        *c = if selected { color } else { mix(*c, color, 0.6) };
                    }
                }
            }
        }
        colors
    }

    fn draw_markers(&self, ui: &egui::Ui, image_rect: egui::Rect) {
        if self.viewport.error.is_some() {
            return;
        }
        let painter = ui.painter_at(image_rect);
        let positions = self.drawn_positions();
        let normals = &self.preview.pose.normals;
        let eye = self.viewport.orbit.camera().eye;
        for fp in &self.session.config().feature_points {
            let Some((mesh_index, _, part)) = self.session.meshes().part_mesh(&fp.part) else {
                continue;
            };
            let Some(&global) = part.vertices.get(fp.vertex as usize) else {
                continue;
            };
            let v = self.display.mesh_range(mesh_index).start + global as usize;
            let Some(&p) = positions.get(v) else {
                continue;
            };
            let Some(at) = self.viewport.project(p, image_rect) else {
                continue;
            };
            let facing = normals
                .get(v)
                .is_none_or(|&n| Vec3::from(n).dot(eye - p) > 0.0);
            let selected = self.selected.is_some_and(|s| s.to_string() == fp.point);
            let (radius, color) = match (selected, facing) {
                (true, _) => (5.5, egui::Color32::YELLOW),
                (false, true) => (3.5, egui::Color32::from_rgb(60, 220, 90)),
                (false, false) => (2.5, egui::Color32::from_rgba_unmultiplied(60, 220, 90, 70)),
            };
            painter.circle_filled(at, radius, color);
            if selected || facing {
                painter.text(
                    at + egui::vec2(6.0, -6.0),
                    egui::Align2::LEFT_BOTTOM,
                    &fp.point,
                    egui::FontId::monospace(if selected { 13.0 } else { 10.0 }),
                    color,
                );
            }
        }
    }

    fn confirm_dialog(&mut self, ctx: &egui::Context) {
        let Some(confirm) = self.confirm.clone() else {
            return;
        };
        let question = match &confirm {
            Confirm::Quit => "The config has unsaved changes.".to_owned(),
            Confirm::DropComments(file) => {
                format!("{file} has comments; the saved file will not have them.")
            }
            Confirm::Replace(path) => {
                format!(
                    "The config has unsaved changes; open {} anyway?",
                    path.display()
                )
            }
        };
        egui::Window::new("Please confirm")
            .collapsible(false)
            .resizable(false)
            .anchor(egui::Align2::CENTER_CENTER, [0.0, 0.0])
            .show(ctx, |ui| {
                ui.label(question);
                ui.horizontal(|ui| match &confirm {
                    Confirm::Quit => {
                        if ui.button("Save and quit").clicked() {
                            self.confirm = None;
                            self.save(false);
                            if !self.session.is_dirty() {
                                self.quit(ctx);
                            }
                        }
                        if ui.button("Quit without saving").clicked() {
                            self.confirm = None;
                            self.quit(ctx);
                        }
                        if ui.button("Cancel").clicked() {
                            self.confirm = None;
                        }
                    }
                    Confirm::DropComments(_) => {
                        if ui.button("Save without the comments").clicked() {
                            self.confirm = None;
                            self.save(true);
                        }
                        if ui.button("Cancel").clicked() {
                            self.confirm = None;
                        }
                    }
                    Confirm::Replace(path) => {
                        if ui.button("Discard changes and open").clicked() {
                            let path = path.clone();
                            self.confirm = None;
                            self.open(path, true);
                        }
                        if ui.button("Cancel").clicked() {
                            self.confirm = None;
                        }
                    }
                });
            });
    }

    fn quit(&mut self, ctx: &egui::Context) {
        self.quit_confirmed = true;
        ctx.send_viewport_cmd(egui::ViewportCommand::Close);
    }

    /// Opens another config or mesh (asking first when the edits are unsaved).
    pub(crate) fn open(&mut self, path: PathBuf, discard: bool) {
        if self.session.is_dirty() && !discard {
            self.confirm = Some(Confirm::Replace(path));
            return;
        }
        let registry = self.registry.clone();
        let opened = EditSession::open(&path, None)
            .map_err(|e| e.to_string())
            .and_then(|session| EditorApp::new(session, registry).map_err(|e| e.to_string()));
        match opened {
            Ok(app) => {
                *self = app;
                self.status = format!("opened {}", path.display());
            }
            Err(e) => self.status = format!("cannot open {}: {e}", path.display()),
        }
    }

    /// Starts over on a session made elsewhere (an imported `.fdp`).
    fn replace_session(&mut self, session: EditSession, what: String) {
        match EditorApp::new(session, self.registry.clone()) {
            Ok(app) => {
                *self = app;
                self.status = what;
            }
            Err(e) => self.status = e.to_string(),
        }
    }
}

impl eframe::App for EditorApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.show(ui);
        let title = format!(
            "xface edit — {}{}",
            self.session.path().display(),
            if self.session.is_dirty() { " •" } else { "" }
        );
        ui.ctx()
            .send_viewport_cmd(egui::ViewportCommand::Title(title));
    }
}

/// Opens the editor window on `session`.
pub fn run(session: EditSession, registry: Registry) -> Result<(), eframe::Error> {
    let app =
        EditorApp::new(session, registry).map_err(|e| eframe::Error::AppCreation(e.into()))?;
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default().with_inner_size([1280.0, 800.0]),
        ..Default::default()
    };
    eframe::run_native("xface edit", options, Box::new(|_| Ok(Box::new(app))))
}

/// The FAP frame the sliders set.
fn slider_frame(sliders: &BTreeMap<u32, f32>) -> FapFrame {
    let mut frame = FapFrame::new();
    for (&fap, &value) in sliders {
        if let Some(id) = FapId::new(fap)
            && value != 0.0
        {
            frame.set(id, value);
        }
    }
    frame
}

/// A face of the config's meshes and nothing else, for drawing while the config itself does
/// not load (no FAPU yet, a zone in the making).
fn display_face(file: &ConfigFile, registry: &Registry) -> Result<Face, SessionError> {
    let mut bare = file.config.clone();
    bare.feature_points.clear();
    bare.regions.clear();
    bare.morph_targets.clear();
    bare.phoneme_maps.clear();
    bare.every_region = None;
    bare.presets.clear();
    bare.pivots = Default::default();
    bare.fapu = FapuConfig::Explicit(Fapu {
        es0: 1.0,
        irisd0: 1.0,
        ens0: 1.0,
        mns0: 1.0,
        mw0: 1.0,
    });
    let bare_file = ConfigFile::from_config(bare, &file.path);
    let (check, face) = load_face(&bare_file, registry, &LoadOptions::default());
    face.ok_or_else(|| {
        let problems: Vec<String> = check.problems.iter().map(ToString::to_string).collect();
        SessionError::MeshesDoNotLoad(problems.join("; "))
    })
}

/// The config's skin part, else the face's first part.
fn skin_part(config: &FaceConfig, face: &Face) -> String {
    config
        .meshes
        .iter()
        .flat_map(|m| &m.parts)
        .find(|p| p.role == PartRole::Skin)
        .map(|p| p.name.clone())
        .or_else(|| face.parts.first().map(|p| p.name.clone()))
        .unwrap_or_default()
}

fn hue_color(hue: f32) -> [f32; 3] {
    let h = hue * 6.0;
    let x = 1.0 - (h % 2.0 - 1.0).abs();
    match h as u32 {
        0 => [1.0, x, 0.0],
        1 => [x, 1.0, 0.0],
        2 => [0.0, 1.0, x],
        3 => [0.0, x, 1.0],
        4 => [x, 0.0, 1.0],
        _ => [1.0, 0.0, x],
    }
}

fn mix(a: [f32; 3], b: [f32; 3], t: f32) -> [f32; 3] {
    [0, 1, 2].map(|i| a[i] * (1.0 - t) + b[i] * t)
}
