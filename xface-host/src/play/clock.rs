//! Real time: the clock of a player that can pause and jump, and the soundtrack that follows it.
//!
//! The clock is the wall clock from the moment the audio started (at the offset it was started
//! from), and the audio is restarted at the clock's time on every seek or resume, so picture and
//! sound stay together. Audio plays through `ffplay` (part of ffmpeg); without it, or without
//! an audio device, [`Soundtrack`] goes silent and says why once.

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Wall-clock animation time that can pause and jump.
#[derive(Clone, Copy, Debug, Default)]
pub struct Clock {
    offset: f64,
    started: Option<Instant>,
}

impl Clock {
    /// Seconds into the animation.
    pub fn now(&self) -> f64 {
        self.offset + self.started.map_or(0.0, |s| s.elapsed().as_secs_f64())
    }

    /// Whether the clock runs (not paused).
    pub fn running(&self) -> bool {
        self.started.is_some()
    }

    /// Runs from `time` (clamped to 0) on.
    pub fn start_at(&mut self, time: f64) {
        self.offset = time.max(0.0);
        self.started = Some(Instant::now());
    }

    /// How long until the clock reads `time`: zero when it has passed (or `time` is NaN), the
    /// longest `Duration` for a time past it, `None` while paused.
    pub fn until(&self, time: f64) -> Option<Duration> {
        let seconds = (time - self.now()).max(0.0);
        self.running()
            .then(|| Duration::try_from_secs_f64(seconds).unwrap_or(Duration::MAX))
    }

    /// Stops where it is.
    pub fn pause(&mut self) {
        self.offset = self.now();
        self.started = None;
    }
}

/// A WAV played by `ffplay` from a given time.
#[derive(Debug)]
pub struct Soundtrack {
    wav: Option<PathBuf>,
    child: Option<Child>,
    silent: bool,
    notice: Option<String>,
}

impl Soundtrack {
    /// The soundtrack of `wav` (`None`: silence), not playing yet.
    pub fn new(wav: Option<PathBuf>) -> Soundtrack {
        Soundtrack {
            wav,
            child: None,
            silent: false,
            notice: None,
        }
    }

    /// Plays from `time` seconds (stopping what played before).
    pub fn start(&mut self, time: f64) {
        self.stop();
        let Some(wav) = self.wav.as_ref().filter(|_| !self.silent) else {
            return;
        };
        let spawned = Command::new("ffplay")
            .args(["-nodisp", "-autoexit", "-loglevel", "error", "-ss"])
            .arg(format!("{time:.3}"))
            .arg(wav)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn();
        match spawned {
            Ok(child) => self.child = Some(child),
            Err(_) => self.go_silent("no audio player (ffplay, from ffmpeg) was found"),
        }
    }

    /// Notices an audio player that died at once (no audio device) and goes silent.
    pub fn check(&mut self) {
        let Some(child) = self.child.as_mut() else {
            return;
        };
        if let Ok(Some(status)) = child.try_wait()
            && !status.success()
        {
            let mut reason = String::new();
            if let Some(mut stderr) = child.stderr.take() {
                let _ = std::io::Read::read_to_string(&mut stderr, &mut reason);
            }
            self.child = None;
            let reason = reason
                .lines()
                .last()
                .unwrap_or("no audio device")
                .to_owned();
            self.go_silent(&format!("the audio could not play ({reason})"));
        }
    }

    /// Why the soundtrack went silent, once (drained).
    pub fn take_notice(&mut self) -> Option<String> {
        self.notice.take()
    }

    fn go_silent(&mut self, why: &str) {
        if !self.silent {
            self.notice = Some(format!("{why}; playing silently"));
        }
        self.silent = true;
    }

    /// Stops playing.
    pub fn stop(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

impl Drop for Soundtrack {
    fn drop(&mut self) {
        self.stop();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_time_until_a_frame_counts_from_where_the_clock_started() {
        let mut clock = Clock::default();
        assert_eq!(clock.until(1.0), None);
        clock.start_at(2.0);
        let until = clock.until(2.5).unwrap();
        assert!(
            until <= Duration::from_millis(500) && until > Duration::from_millis(400),
            "{until:?}"
        );
        assert_eq!(clock.until(1.0), Some(Duration::ZERO));
        assert_eq!(clock.until(f64::NAN), Some(Duration::ZERO));
        assert_eq!(clock.until(f64::INFINITY), Some(Duration::MAX));
        clock.pause();
        assert_eq!(clock.until(3.0), None);
    }

    #[test]
    fn the_clock_pauses_and_jumps() {
        let mut clock = Clock::default();
        assert_eq!(clock.now(), 0.0);
        assert!(!clock.running());
        clock.start_at(2.0);
        assert!(clock.running() && clock.now() >= 2.0);
        clock.pause();
        let paused = clock.now();
        assert!((2.0..2.5).contains(&paused), "{paused}");
        assert_eq!(clock.now(), paused, "a paused clock stands");
        clock.start_at(-1.0);
        assert!(clock.now() < 0.5, "clamped to 0");
    }

    #[test]
    fn a_silent_soundtrack_plays_nothing_and_says_nothing() {
        let mut soundtrack = Soundtrack::new(None);
        soundtrack.start(0.0);
        soundtrack.check();
        assert_eq!(soundtrack.take_notice(), None);
    }
}
