//! What a live player shows, shared between the thread that plays and the window that draws:
//! the face (by its config), its newest pose, a title.
//!
//! **Invariant:** a pose is drawn only on the face it was made for: each face set gets a new
//! generation, and a pose carries the generation it was published under.

use std::path::PathBuf;
use std::sync::{Arc, Mutex, MutexGuard};

use crate::face::Pose;

/// A handle on what is shown; clones share it.
#[derive(Clone, Default)]
pub struct Stage(Arc<Mutex<Shown>>);

#[derive(Default)]
struct Shown {
    config: Option<PathBuf>,
    generation: u64,
    pose: Option<(u64, Pose)>,
    title: String,
    dirty: bool,
    quit: bool,
}

/// The newest frame, as the window reads it.
pub struct Showing<'s> {
    shown: MutexGuard<'s, Shown>,
}

impl Showing<'_> {
    /// The newest pose, when it was made for the face of `generation`.
    pub fn pose(&self, generation: u64) -> Option<&Pose> {
        match &self.shown.pose {
            Some((g, pose)) if *g == generation => Some(pose),
            _ => None,
        }
    }

    /// The title to show.
    pub fn title(&self) -> &str {
        &self.shown.title
    }

    /// Marks the frame drawn.
    pub fn drawn(&mut self) {
        self.shown.dirty = false;
    }
}

impl Stage {
    /// Nothing shown yet: the built-in head at rest.
    pub fn new() -> Stage {
        Stage::default()
    }

    fn lock(&self) -> MutexGuard<'_, Shown> {
        // A player that panicked holding the lock leaves its last frame: still worth showing.
        self.0
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    /// Shows the face of this config from now on (`None`: the built-in head).
    pub fn set_face(&self, config: Option<PathBuf>) {
        let mut shown = self.lock();
        shown.config = config;
        shown.generation += 1;
        shown.pose = None;
        shown.dirty = true;
    }

    /// Publishes a pose of the current face and a title.
    pub fn publish(&self, pose: &Pose, title: String) {
        let mut shown = self.lock();
        let generation = shown.generation;
        match &mut shown.pose {
            Some((g, newest)) if *g == generation => {
                newest.positions.clone_from(&pose.positions);
                newest.normals.clone_from(&pose.normals);
                newest.head = pose.head;
            }
            slot => *slot = Some((generation, pose.clone())),
        }
        shown.title = title;
        shown.dirty = true;
    }

    /// Asks the window to close.
    pub fn quit(&self) {
        self.lock().quit = true;
    }

    /// Whether the window was asked to close.
    pub fn quitting(&self) -> bool {
        self.lock().quit
    }

    /// The face shown: its generation and config.
    pub fn face(&self) -> (u64, Option<PathBuf>) {
        let shown = self.lock();
        (shown.generation, shown.config.clone())
    }

    /// Whether something was published since the last frame drawn.
    pub fn dirty(&self) -> bool {
        self.lock().dirty
    }

    /// The newest frame, held until the guard drops.
    pub fn showing(&self) -> Showing<'_> {
        Showing { shown: self.lock() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(x: f32) -> Pose {
        let mut pose = Pose::default();
        pose.positions = vec![[x, 0.0, 0.0]];
        pose
    }

    #[test]
    fn a_pose_is_shown_only_on_its_own_face() {
        let stage = Stage::new();
        stage.publish(&pose(1.0), "playing".into());
        let (first, config) = stage.face();
        assert_eq!(config, None);
        assert!(stage.dirty());
        {
            let mut showing = stage.showing();
            assert_eq!(showing.pose(first).unwrap().positions[0][0], 1.0);
            assert_eq!(showing.title(), "playing");
            showing.drawn();
        }
        assert!(!stage.dirty());
        stage.set_face(Some("other.face.ron".into()));
        let (second, config) = stage.face();
        assert_eq!(second, first + 1);
        assert_eq!(config, Some(PathBuf::from("other.face.ron")));
        assert!(stage.showing().pose(second).is_none());
        stage.publish(&pose(2.0), "again".into());
        let showing = stage.showing();
        assert!(showing.pose(first).is_none(), "an old face's pose is gone");
        assert_eq!(showing.pose(second).unwrap().positions[0][0], 2.0);
    }

    #[test]
    fn quitting_is_seen_by_every_clone() {
        let stage = Stage::new();
        let window = stage.clone();
        assert!(!window.quitting());
        stage.quit();
        assert!(window.quitting());
    }
}
