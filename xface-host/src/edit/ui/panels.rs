//! The editor's panels: the file bar, the feature-point list and the pages of the side panel.

use std::path::{Path, PathBuf};

use eframe::egui;

use crate::config::{
    ConfigFile, FapConventions, FapuConfig, InfluenceConfig, MorphCategory, MorphSource, PartRole,
    PathRebase, Zone,
};
use crate::mpeg4::{FAP_TABLE, FEATURE_POINTS, FapMotion, FeaturePointId, fap_info};
use crate::plugin_api::{Falloff, FapId};

use super::super::ops;
use super::super::session::EditSession;
use super::{EditorApp, Page, Tool};

/// Slider range of a translational FAP, in its units.
const FAP_RANGE: f32 = 1024.0;
/// Slider range of a rotational FAP, in 1e-5 rad (about 30°).
const ANGLE_RANGE: f32 = 52_000.0;

impl EditorApp {
    pub(super) fn top_bar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            let save = if self.session.is_dirty() {
                "Save •"
            } else {
                "Save"
            };
            if ui
                .button(save)
                .on_hover_text("save the config (atomically)")
                .clicked()
            {
                self.save(false);
            }
            if history_button(ui, "Undo", self.session.undo_label()) {
                self.undo();
            }
            if history_button(ui, "Redo", self.session.redo_label()) {
                self.redo();
            }
            ui.separator();
            ui.label("Click:");
            ui.selectable_value(&mut self.tool, Tool::Assign, "Assign point");
            ui.selectable_value(&mut self.tool, Tool::PaintIn, "Paint zone in");
            ui.selectable_value(&mut self.tool, Tool::PaintOut, "Paint zone out");
            ui.selectable_value(&mut self.tool, Tool::Look, "Look");
            ui.separator();
            if ui.button("Reset view").clicked() {
                self.viewport.reset_camera();
                self.needs_render = true;
            }
            if ui.checkbox(&mut self.show_all_zones, "All zones").changed() {
                self.needs_render = true;
            }
            ui.separator();
            let path = self.session.path();
            let name = path.file_name().map_or_else(
                || path.display().to_string(),
                |n| n.to_string_lossy().into_owned(),
            );
            ui.label(name).on_hover_text(path.display().to_string());
        });
    }

    pub(super) fn point_list(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            let label = ui.label("Part");
            let parts: Vec<String> = self.display.parts.iter().map(|p| p.name.clone()).collect();
            egui::ComboBox::from_id_salt("part")
                .selected_text(self.part.clone())
                .show_ui(ui, |ui| {
                    for part in parts {
                        ui.selectable_value(&mut self.part, part.clone(), part);
                    }
                })
                .response
                .labelled_by(label.id);
        });
        self.part_roles(ui);
        let placed = ops::placed_points(self.session.config());
        ui.label(format!(
            "{} of 84 feature points placed ([x] placed, [ ] not)",
            placed.len()
        ));
        egui::ScrollArea::vertical().show(ui, |ui| {
            for group in 2..=11u8 {
                let points: Vec<FeaturePointId> = FEATURE_POINTS
                    .iter()
                    .map(|info| info.id)
                    .filter(|id| id.group() == group)
                    .collect();
                let done = points.iter().filter(|p| placed.contains(p)).count();
                let open = self.selected.is_some_and(|s| s.group() == group);
                egui::CollapsingHeader::new(format!(
                    "{group} {} ({done}/{})",
                    group_name(group),
                    points.len()
                ))
                .id_salt(("group", group))
                .default_open(open)
                .show(ui, |ui| {
                    for id in points {
                        let mark = if placed.contains(&id) { "[x]" } else { "[ ]" };
                        let text = format!("{mark} {id}");
                        let selected = self.selected == Some(id);
                        if ui
                            .selectable_label(selected, text)
                            .on_hover_text(id.description())
                            .clicked()
                        {
                            self.select_point(Some(id));
                            self.page = Page::Point;
                            self.needs_render = true;
                        }
                    }
                });
            }
        });
    }

    /// What each part of the mesh is (the skin, an eyeball, teeth…): a bare OBJ says it only
    /// by name.
    fn part_roles(&mut self, ui: &mut egui::Ui) {
        let parts: Vec<String> = self.display.parts.iter().map(|p| p.name.clone()).collect();
        egui::CollapsingHeader::new("Part roles").show(ui, |ui| {
            for part in parts {
                let current = ops::part_role(self.session.config(), &part);
                let mut role = current;
                ui.horizontal(|ui| {
                    let label = ui.label(&part);
                    egui::ComboBox::from_id_salt(("role", &part))
                        .selected_text(role.name())
                        .show_ui(ui, |ui| {
                            for choice in PartRole::ALL {
                                ui.selectable_value(&mut role, choice, choice.name());
                            }
                        })
                        .response
                        .labelled_by(label.id);
                });
                if role != current {
                    self.edit(&format!("{part} is {}", role.name()), |config, meshes| {
                        ops::set_part_role(config, meshes, &part, role)
                    });
                }
            }
        });
    }

    pub(super) fn side_panel(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            for (page, name) in [
                (Page::Point, "Point"),
                (Page::Regions, "Regions"),
                (Page::Fapu, "FAPU"),
                (Page::Preview, "Preview"),
                (Page::Morphs, "Morph targets"),
                (Page::Files, "Files"),
            ] {
                ui.selectable_value(&mut self.page, page, name);
            }
        });
        ui.separator();
        egui::ScrollArea::vertical().show(ui, |ui| match self.page {
            Page::Point => self.point_page(ui),
            Page::Regions => self.regions_page(ui),
            Page::Fapu => self.fapu_page(ui),
            Page::Preview => self.preview_page(ui),
            Page::Morphs => self.morphs_page(ui),
            Page::Files => self.files_page(ui),
        });
    }

    fn point_page(&mut self, ui: &mut egui::Ui) {
        let Some(point) = self.selected else {
            ui.label("Select a feature point in the list.");
            return;
        };
        ui.heading(format!("Feature point {point}"));
        ui.label(point.description());
        let placed = ops::placements(self.session.config(), self.session.meshes(), point);
        if placed.is_empty() {
            ui.colored_label(
                egui::Color32::LIGHT_RED,
                "not placed: click its vertex in the view",
            );
        }
        for p in &placed {
            ui.horizontal(|ui| {
                let [x, y, z] = p.position;
                ui.label(format!(
                    "on {} vertex {} at ({x:.3}, {y:.3}, {z:.3})",
                    p.part, p.vertex
                ));
                if ui.small_button("Unassign").clicked() {
                    let part = p.part.clone();
                    self.edit(&format!("unassign {point} from {part}"), |config, _| {
                        ops::unassign_point(config, point, &part);
                        Ok(())
                    });
                }
            });
        }
        ui.horizontal(|ui| {
            let mut vertex = placed.first().map_or(0, |p| p.vertex);
            let label = ui.label("Vertex");
            let typed = ui
                .add(egui::DragValue::new(&mut vertex).range(0..=u32::MAX))
                .labelled_by(label.id);
            if typed.changed() {
                self.assign_selected(vertex);
            }
        });
        match point.twin() {
            Some(twin) => {
                ui.horizontal(|ui| {
                    ui.checkbox(
                        &mut self.mirror_on_assign,
                        format!("Place {twin} too (mirrored)"),
                    );
                    if ui.button(format!("Mirror to {twin}")).clicked() {
                        self.edit(&format!("mirror {point} to {twin}"), |config, meshes| {
                            ops::mirror_point(config, meshes, point).map(|_| ())
                        });
                    }
                });
            }
            None => {
                ui.label("on the midline: no twin");
            }
        }
        ui.separator();
        self.zone_tools(ui, point);
    }

    fn zone_tools(&mut self, ui: &mut egui::Ui, point: FeaturePointId) {
        ui.heading("Zone of influence");
        ui.horizontal(|ui| {
            let label = ui.label("Region");
            let mut names: Vec<String> = self
                .session
                .config()
                .regions
                .iter()
                .map(|r| r.name.clone())
                .collect();
            let default = ops::default_region_name(point).to_owned();
            if !names.contains(&default) {
                names.push(default);
            }
            egui::ComboBox::from_id_salt("zone-region")
                .selected_text(self.region.clone())
                .show_ui(ui, |ui| {
                    for name in names {
                        ui.selectable_value(&mut self.region, name.clone(), name);
                    }
                })
                .response
                .labelled_by(label.id);
            ui.add(egui::TextEdit::singleline(&mut self.region).desired_width(90.0))
                .labelled_by(label.id);
        });
        let region = self.region.clone();
        match ops::find_zone(self.session.config(), &region, point) {
            Some((r, p)) => {
                let zone = &self.session.config().regions[r].points[p].zone;
                let count = ops::zone_vertices(
                    self.session.config(),
                    self.session.meshes(),
                    &region,
                    point,
                )
                .map_or(0, |v| v.len());
                ui.label(format!("{} · {count} vertices", zone_text(zone)));
            }
            None => {
                ui.label(format!("{point} has no zone in `{region}` yet"));
            }
        }
        ui.horizontal(|ui| {
            let label = ui.label("Distance");
            ui.add(
                egui::DragValue::new(&mut self.zone_distance)
                    .speed(0.01)
                    .range(1e-4..=1e6),
            )
            .labelled_by(label.id);
            for (name, geodesic) in [("Zone by radius", false), ("Zone by geodesic", true)] {
                if ui.button(name).clicked() {
                    let zone = if geodesic {
                        Zone::Geodesic(self.zone_distance)
                    } else {
                        Zone::Radius(self.zone_distance)
                    };
                    let label = format!("{} zone of {point} in {region}", zone_text(&zone));
                    self.edit(&label, |config, meshes| {
                        ops::set_zone(config, meshes, &region, point, zone).map(|_| ())
                    });
                    self.needs_render = true;
                }
            }
        });
        ui.horizontal(|ui| {
            for (name, steps) in [("Grow", 1), ("Shrink", -1)] {
                if ui.button(name).clicked() {
                    self.edit(
                        &format!("{name} zone of {point} in {region}"),
                        |config, meshes| ops::grow_zone(config, meshes, &region, point, steps),
                    );
                }
            }
            let label = ui.label("Brush");
            ui.add(
                egui::DragValue::new(&mut self.brush)
                    .speed(0.005)
                    .range(0.0..=1e6),
            )
            .labelled_by(label.id);
        });
        ui.horizontal(|ui| {
            if ui
                .button("Auto-zones: every placed point")
                .on_hover_text(
                    "as `xface fdp auto-zones --geodesic D`: the distance above along the skin",
                )
                .clicked()
            {
                let rule = Zone::Geodesic(self.zone_distance);
                if let Some(report) = self.edit("auto zones", |config, meshes| {
                    ops::auto_zones(config, meshes, &rule, &[], false)
                }) {
                    self.status = format!(
                        "auto zones: {} set, {} added, new regions: {}",
                        report.updated,
                        report.added,
                        report.regions.join(", ")
                    );
                }
            }
        });
    }

    fn regions_page(&mut self, ui: &mut egui::Ui) {
        let mut edited = self.session.config().clone();
        let mut label = String::new();
        let deformers: Vec<(String, Vec<crate::plugin_api::ParamInfo>)> = self
            .registry
            .deformers()
            .iter()
            .map(|e| (e.info.name.clone(), e.info.params.clone()))
            .collect();
        if edited.regions.is_empty() {
            ui.label("No regions yet: give a feature point a zone (Point page).");
        }
        let mut apply_params: Option<(String, String, String)> = None;
        let mut remove_region = None;
        for (r, region) in edited.regions.iter_mut().enumerate() {
            egui::CollapsingHeader::new(format!(
                "{} — {} on {} ({} points)",
                region.name,
                region.deformer,
                region.part,
                region.points.len()
            ))
            .id_salt(("region", r))
            .default_open(region.name == self.region)
            .show(ui, |ui| {
                ui.horizontal(|ui| {
                    let label = ui.label("Deformer");
                    let mut choice = region.deformer.clone();
                    egui::ComboBox::from_id_salt(("deformer", r))
                        .selected_text(choice.clone())
                        .show_ui(ui, |ui| {
                            for (name, _) in &deformers {
                                ui.selectable_value(&mut choice, name.clone(), name);
                            }
                        })
                        .response
                        .labelled_by(label.id);
                    if choice != region.deformer {
                        apply_params = Some((region.name.clone(), choice, String::new()));
                    }
                    if ui.small_button("Remove region").clicked() {
                        remove_region = Some(r);
                    }
                });
                if let Some((_, params)) = deformers.iter().find(|(n, _)| *n == region.deformer) {
                    let current = region
                        .params
                        .as_ref()
                        .map(|p| ops::param_fields(p.get_ron()))
                        .unwrap_or_default();
                    // One field per parameter the deformer describes; empty is its default.
                    for info in params {
                        let key = (
                            region.name.clone(),
                            region.deformer.clone(),
                            info.name.clone(),
                        );
                        let text = self.params_text.entry(key).or_insert_with(|| {
                            current.get(&info.name).cloned().unwrap_or_default()
                        });
                        ui.horizontal(|ui| {
                            let label = ui.label(&info.name).on_hover_text(&info.description);
                            ui.add(
                                egui::TextEdit::singleline(text)
                                    .hint_text(format!("{} (default)", info.default))
                                    .desired_width(160.0),
                            )
                            .on_hover_text(&info.description)
                            .labelled_by(label.id);
                        });
                    }
                    if ui.button("Apply params").clicked() {
                        let texts: Vec<(String, String)> = params
                            .iter()
                            .map(|info| {
                                let key = (
                                    region.name.clone(),
                                    region.deformer.clone(),
                                    info.name.clone(),
                                );
                                (
                                    info.name.clone(),
                                    self.params_text.get(&key).cloned().unwrap_or_default(),
                                )
                            })
                            .collect();
                        let ron = ops::params_from_fields(
                            texts.iter().map(|(n, v)| (n.as_str(), v.as_str())),
                        );
                        apply_params = Some((region.name.clone(), region.deformer.clone(), ron));
                    }
                }
                let mut remove_point = None;
                for (p, zone_point) in region.points.iter_mut().enumerate() {
                    ui.separator();
                    ui.horizontal(|ui| {
                        ui.strong(&zone_point.point);
                        let zone_label = ui.label(zone_text(&zone_point.zone));
                        if let Zone::Radius(d) | Zone::Geodesic(d) = &mut zone_point.zone
                            && ui
                                .add(egui::DragValue::new(d).speed(0.005).range(1e-4..=1e6))
                                .labelled_by(zone_label.id)
                                .changed()
                        {
                            label =
                                format!("zone distance of {} in {}", zone_point.point, region.name);
                        }
                        if ui.small_button("Remove").clicked() {
                            remove_point = Some(p);
                        }
                    });
                    let mut remove_influence = None;
                    for (i, influence) in zone_point.influences.iter_mut().enumerate() {
                        ui.horizontal(|ui| {
                            if influence_row(ui, influence, (r, p, i)) {
                                label = format!(
                                    "influence of FAP {} on {} in {}",
                                    influence.fap, zone_point.point, region.name
                                );
                            }
                            if ui.small_button("x").clicked() {
                                remove_influence = Some(i);
                            }
                        });
                    }
                    if let Some(i) = remove_influence {
                        zone_point.influences.remove(i);
                        label = format!("remove an influence of {}", zone_point.point);
                    }
                    if ui.small_button("+ influence").clicked() {
                        let fap = zone_point
                            .point
                            .parse::<FeaturePointId>()
                            .ok()
                            .and_then(|id| ops::default_influences(id).first().map(|i| i.fap))
                            .unwrap_or(3);
                        zone_point.influences.push(InfluenceConfig {
                            fap,
                            weight: 0.5,
                            falloff: Falloff::Spherical,
                        });
                        label = format!("add an influence to {}", zone_point.point);
                    }
                }
                if let Some(p) = remove_point {
                    let removed = region.points.remove(p);
                    label = format!("remove {} from {}", removed.point, region.name);
                }
            });
        }
        if let Some(r) = remove_region {
            let removed = edited.regions.remove(r);
            label = format!("remove region {}", removed.name);
        }
        if !label.is_empty() {
            self.session.replace(&label, edited);
            self.status = label;
        }
        if let Some((region, deformer, params)) = apply_params {
            self.edit(
                &format!("deformer of {region}: {deformer} {params}"),
                |config, _| ops::set_deformer(config, &region, &deformer, &params),
            );
        }
    }

    fn fapu_page(&mut self, ui: &mut egui::Ui) {
        let estimate = ops::estimate_fapu(self.session.config(), self.session.meshes());
        let computed = matches!(self.session.config().fapu, FapuConfig::Computed);
        ui.label("FAPU: distances of the neutral face, in mesh units (ISO/IEC 14496-2).");
        egui::Grid::new("fapu").striped(true).show(ui, |ui| {
            ui.strong("unit");
            ui.strong("from the points");
            ui.strong("typed");
            ui.end_row();
            let typed = &mut self.typed_fapu;
            let fields = [
                (&mut typed.es0, estimate.es0, "ES0", "3.5, 3.6"),
                (
                    &mut typed.irisd0,
                    estimate.irisd0,
                    "IRISD0",
                    "3.1, 3.3 or 3.2, 3.4",
                ),
                (&mut typed.ens0, estimate.ens0, "ENS0", "3.5 or 3.6, 9.15"),
                (&mut typed.mns0, estimate.mns0, "MNS0", "9.15, 2.2"),
                (&mut typed.mw0, estimate.mw0, "MW0", "8.3, 8.4"),
            ];
            for (value, from_points, name, needs) in fields {
                let label = ui.label(name);
                match from_points {
                    Some(v) => ui.label(format!("{v:.5}")),
                    None => ui.weak(format!("needs {needs}")),
                };
                ui.add(egui::DragValue::new(value).speed(0.001).range(0.0..=1e6))
                    .labelled_by(label.id);
                ui.end_row();
            }
        });
        ui.label(if computed {
            "The config computes them from the feature points when it loads."
        } else {
            "The config gives them explicitly."
        });
        ui.horizontal(|ui| {
            if ui
                .button("Points, else typed")
                .on_hover_text(
                    "write explicit FAPU: computed where the points allow, typed elsewhere",
                )
                .clicked()
            {
                let typed = self.typed_fapu;
                if let Some(fapu) = self
                    .edit("FAPU from the points and typed values", |config, meshes| {
                        ops::set_fapu_from_points(config, meshes, Some(typed))
                    })
                {
                    self.typed_fapu = fapu;
                }
            }
            if ui.button("Use typed").clicked() {
                let typed = self.typed_fapu;
                self.edit("typed FAPU", |config, _| {
                    config.fapu = FapuConfig::Explicit(typed);
                    Ok(())
                });
            }
            if ui.button("Compute on load").clicked() {
                self.edit("FAPU computed on load", |config, _| {
                    config.fapu = FapuConfig::Computed;
                    Ok(())
                });
            }
        });
    }

    fn preview_page(&mut self, ui: &mut egui::Ui) {
        if self.preview.problems.is_empty() {
            ui.label("The face loads.").on_hover_text(format!(
                "loaded and bound in {:.1} ms",
                self.preview.bind_ms
            ));
        } else {
            ui.colored_label(egui::Color32::LIGHT_RED, "The config does not load yet:");
            for problem in self.preview.problems.iter().take(8) {
                ui.label(problem);
            }
        }
        ui.horizontal(|ui| {
            let label = ui.label("Play");
            ui.add(
                egui::TextEdit::singleline(&mut self.anim_field).hint_text("file.fap or file.anim"),
            )
            .labelled_by(label.id);
            if ui.button("Play").clicked() {
                let file = self.anim_field.clone();
                self.play_file(&file);
            }
            if ui.button("Stop").clicked() {
                self.playback = None;
                self.last_pose_key = None;
            }
        });
        if ui.button("Reset sliders").clicked() {
            self.sliders.clear();
        }
        for group in 1..=10u8 {
            let faps: Vec<_> = FAP_TABLE
                .iter()
                .filter(|f| f.group == group && !f.id().is_high_level())
                .collect();
            if faps.is_empty() {
                continue;
            }
            egui::CollapsingHeader::new(format!("FAP group {group}: {}", fap_group_name(group)))
                .id_salt(("fap-group", group))
                .default_open(group == 2)
                .show(ui, |ui| {
                    for info in faps {
                        let range = match info.motion() {
                            FapMotion::Rotation(_) => ANGLE_RANGE,
                            _ => FAP_RANGE,
                        };
                        let number = u32::from(info.number);
                        let mut value = self.sliders.get(&number).copied().unwrap_or(0.0);
                        let slider = egui::Slider::new(&mut value, -range..=range)
                            .text(format!("{number} {}", info.name));
                        if ui.add(slider).changed() {
                            self.sliders.insert(number, value);
                        }
                    }
                });
        }
    }

    fn morphs_page(&mut self, ui: &mut egui::Ui) {
        let targets: Vec<(String, MorphCategory, String)> = self
            .session
            .config()
            .morph_targets
            .iter()
            .map(|t| {
                let source = match &t.source {
                    MorphSource::Meshes(files) => files.join(", "),
                    MorphSource::Faps(faps) => format!("{} FAPs", faps.len()),
                };
                (t.name.clone(), t.category, source)
            })
            .collect();
        ui.label(format!("{} morph targets", targets.len()));
        for (name, category, source) in targets {
            ui.horizontal(|ui| {
                ui.label(format!("{name} ({category:?}): {source}"));
                if ui.small_button("Remove").clicked() {
                    self.edit(&format!("remove morph target {name}"), |config, _| {
                        config.morph_targets.retain(|t| t.name != name);
                        Ok(())
                    });
                }
            });
        }
        ui.separator();
        ui.horizontal(|ui| {
            let label = ui.label("Name");
            ui.text_edit_singleline(&mut self.morph_name)
                .labelled_by(label.id);
        });
        ui.horizontal(|ui| {
            ui.label("Category");
            for (category, name) in [
                (MorphCategory::Viseme, "Viseme"),
                (MorphCategory::Expression, "Expression"),
                (MorphCategory::Modifier, "Modifier"),
            ] {
                ui.selectable_value(&mut self.morph_category, category, name);
            }
        });
        if ui
            .button("Capture the slider pose")
            .on_hover_text("a FAP-defined target: the FAP values of the sliders now")
            .clicked()
        {
            let (name, category, sliders) = (
                self.morph_name.clone(),
                self.morph_category,
                self.sliders.clone(),
            );
            if name.trim().is_empty() {
                self.status = "give the target a name".to_owned();
            } else {
                self.edit(&format!("capture {name}"), |config, _| {
                    ops::capture_pose(config, &name, category, &sliders);
                    Ok(())
                });
            }
        }
        ui.horizontal(|ui| {
            let label = ui.label("Target");
            ui.add(egui::TextEdit::singleline(&mut self.morph_file).hint_text("target.obj"))
                .labelled_by(label.id);
            if ui.button("Attach OBJ").clicked() {
                self.attach_morph();
            }
        });
    }

    fn attach_morph(&mut self) {
        let name = self.morph_name.trim().to_owned();
        if name.is_empty() {
            self.status = "give the target a name".to_owned();
            return;
        }
        let path = PathBuf::from(self.morph_file.trim());
        let loaded = match crate::mesh::load_obj(&path) {
            Ok(obj) => obj.mesh,
            Err(e) => {
                self.status = e.to_string();
                return;
            }
        };
        let folder = self.session.file().base_dir().to_owned();
        let relative = relative_to(&path, &folder);
        let category = self.morph_category;
        if self
            .edit(&format!("attach {name}"), |config, meshes| {
                ops::attach_target(config, meshes, &name, category, &[relative], &[loaded])
            })
            .is_some()
        {
            self.session.reload_meshes();
        }
    }

    fn files_page(&mut self, ui: &mut egui::Ui) {
        let label = ui.label("A path (relative to the folder the editor was started in):");
        ui.text_edit_singleline(&mut self.path_field)
            .labelled_by(label.id);
        let path = PathBuf::from(self.path_field.trim());
        ui.horizontal_wrapped(|ui| {
            if ui
                .button("Open")
                .on_hover_text("a .face.ron config or a bare .obj mesh")
                .clicked()
            {
                self.open(path.clone(), false);
            }
            if ui
                .button("Save as")
                .on_hover_text("never replaces an existing file")
                .clicked()
            {
                self.status = match self.session.save_as(&path, false) {
                    Ok(saved) => format!("saved {}", saved.display()),
                    Err(e) => e.to_string(),
                };
            }
            if ui.button("Import .fdp").clicked() {
                self.import_fdp(&path);
            }
            if ui
                .button("Export .fdp")
                .on_hover_text("never replaces an existing file")
                .clicked()
            {
                self.status = export_fdp(self.session.file(), &path);
            }
        });
        if !self.session.unknown_fields().is_empty() {
            ui.colored_label(
                egui::Color32::LIGHT_RED,
                "The file has fields this editor does not know; Save refuses to drop them — use Save as:",
            );
            for field in self.session.unknown_fields() {
                ui.label(field.to_string());
            }
        }
    }

    fn import_fdp(&mut self, path: &Path) {
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "face".to_owned());
        let config_path = PathBuf::from(format!("{stem}.face.ron"));
        let imported = crate::formats::fdp::read_fdp_file(path)
            .map_err(|e| e.to_string())
            .and_then(|fdp| {
                let paths =
                    PathRebase::between_files(path, &config_path).map_err(|e| e.to_string())?;
                crate::config::fdp::import_fdp(&fdp, &stem, &paths, FapConventions::Xface)
                    .map_err(|e| e.to_string())
            });
        match imported {
            Ok(config) => {
                let session =
                    EditSession::from_config(ConfigFile::from_config(config, &config_path));
                self.replace_session(
                    session,
                    format!(
                        "imported {} (unsaved, as {})",
                        path.display(),
                        config_path.display()
                    ),
                );
            }
            Err(e) => self.status = format!("cannot import {}: {e}", path.display()),
        }
    }
}

/// The Undo or Redo button, enabled when there is a step, naming it on hover; true when
/// clicked.
fn history_button(ui: &mut egui::Ui, name: &str, step: Option<&str>) -> bool {
    let hint = step.map_or_else(
        || format!("nothing to {}", name.to_lowercase()),
        str::to_owned,
    );
    ui.add_enabled(step.is_some(), egui::Button::new(name))
        .on_hover_text(hint)
        .clicked()
}

/// One influence's widgets: FAP number and name, weight, falloff. True when changed.
fn influence_row(
    ui: &mut egui::Ui,
    influence: &mut InfluenceConfig,
    id: (usize, usize, usize),
) -> bool {
    let fap = ui.label("FAP");
    let mut changed = ui
        .add(egui::DragValue::new(&mut influence.fap).range(3..=68))
        .labelled_by(fap.id)
        .changed();
    ui.label(FapId::new(influence.fap).map_or("?", |f| fap_info(f).name));
    let weight = ui.label("weight");
    changed |= ui
        .add(egui::DragValue::new(&mut influence.weight).speed(0.01))
        .labelled_by(weight.id)
        .changed();
    let before = influence.falloff;
    egui::ComboBox::from_id_salt(("falloff", id))
        .selected_text(format!("{:?}", influence.falloff))
        .show_ui(ui, |ui| {
            for falloff in [
                Falloff::Spherical,
                Falloff::AlongX,
                Falloff::AlongY,
                Falloff::AlongZ,
                Falloff::Uniform,
            ] {
                ui.selectable_value(&mut influence.falloff, falloff, format!("{falloff:?}"));
            }
        })
        .response
        .on_hover_text("falloff")
        .labelled_by(weight.id);
    changed || before != influence.falloff
}

fn export_fdp(file: &ConfigFile, path: &Path) -> String {
    let result = PathRebase::between_files(&file.path, path)
        .map_err(|e| e.to_string())
        .and_then(|paths| crate::config::fdp::export_fdp(file, &paths).map_err(|e| e.to_string()))
        .and_then(|exported| {
            let text = crate::formats::fdp::write_fdp(&exported.fdp);
            crate::files::write_atomic(path, text.as_bytes(), false)
                .map(|()| exported.warnings)
                .map_err(|e| e.to_string())
        });
    match result {
        Ok(warnings) if warnings.is_empty() => format!("exported {}", path.display()),
        Ok(warnings) => format!("exported {} ({})", path.display(), warnings.join("; ")),
        Err(e) => format!("cannot export {}: {e}", path.display()),
    }
}

/// `path` as written from `folder` (both made absolute first), with `/` separators.
fn relative_to(path: &Path, folder: &Path) -> String {
    let absolute = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_owned());
    let relative =
        pathdiff::diff_paths(absolute(path), absolute(folder)).unwrap_or_else(|| path.to_owned());
    relative.to_string_lossy().replace('\\', "/")
}

fn zone_text(zone: &Zone) -> String {
    match zone {
        Zone::Indices(v) => format!("painted ({} listed)", v.len()),
        Zone::Radius(d) => format!("radius {d:.4}"),
        Zone::Geodesic(d) => format!("geodesic {d:.4}"),
        Zone::MovedBy(target, fraction) => format!("moved by {target} >= {fraction}"),
    }
}

fn group_name(group: u8) -> &'static str {
    match group {
        2 => "chin, jaw, inner lips",
        3 => "eyes",
        4 => "brows",
        5 => "cheeks",
        6 => "tongue",
        7 => "head",
        8 => "outer lips",
        9 => "nose, teeth",
        10 => "ears",
        _ => "hair, skull",
    }
}

fn fap_group_name(group: u8) -> &'static str {
    match group {
        1 => "visemes, expressions",
        2 => "jaw, chin, inner lips, corners, midlip",
        3 => "eyeballs, pupils, eyelids",
        4 => "eyebrows",
        5 => "cheeks",
        6 => "tongue",
        7 => "head rotation",
        8 => "outer lips",
        9 => "nose",
        _ => "ears",
    }
}
