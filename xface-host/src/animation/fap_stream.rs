//! FAP files and streams as an animation source.
//!
//! A FAP file's frame `k` is at `k / fps` seconds. Sampling at another rate either holds the
//! last frame ([`Sampling::Hold`], what Xface's player does) or interpolates linearly between
//! frame `k` and `k + 1` ([`Sampling::Linear`]) for every FAP present in both; FAP 1 and FAP 2
//! and FAPs present in only one of them hold. A file is read whole and can seek anywhere; a
//! stream (stdin, later a socket) is read as time advances, one frame ahead, with the
//! streaming reader, and cannot go back.

use std::io::BufRead;
use std::path::Path;

use serde::Deserialize;
use xface_plugin_api::{
    AnimationSource, FaceState, FapFrame, PluginInfo, SourceContext, SourceError, SourceFactory,
    SourceTiming, parse_params,
};

use crate::formats::fap::{FapError, FapHeader, FapReader, FapRecord, FapSequence};

/// How a FAP file is sampled between its frames.
#[derive(Clone, Copy, PartialEq, Eq, Debug, Default, Deserialize)]
pub enum Sampling {
    /// The frame at or before the time.
    #[default]
    Hold,
    /// Linear interpolation between the frames on either side.
    Linear,
}

/// The frame index at or before `time` and how far the time is past it (in frames, `0..1`).
/// Times within a millionth of a frame of a frame's own time give that frame exactly.
fn frame_position(time: f64, fps: f64, frames: usize) -> (usize, f32) {
    let position = (time.max(0.0) * fps).max(0.0);
    let nearest = position.round();
    let position = if (position - nearest).abs() < 1e-6 {
        nearest
    } else {
        position
    };
    let index = position.floor() as usize;
    let last = frames.saturating_sub(1);
    if index >= last {
        (last, 0.0)
    } else {
        (index, (position - index as f64) as f32)
    }
}

/// Frame `a`, or the blend toward `b` by `fraction` under `sampling`, into `out`.
fn sample_between(
    a: &FapFrame,
    b: Option<&FapFrame>,
    fraction: f32,
    sampling: Sampling,
    out: &mut FapFrame,
) {
    out.clone_from(a);
    let Some(b) = b.filter(|_| sampling == Sampling::Linear && fraction > 0.0) else {
        return;
    };
    for (fap, va) in a.low_level() {
        if let Some(vb) = b.get(fap) {
            out.set(fap, va + (vb - va) * fraction);
        }
    }
}

/// A FAP file read whole.
pub struct FapFileSource {
    sequence: FapSequence,
    sampling: Sampling,
    /// What the file holds and is not played, said once.
    notices: Vec<String>,
}

impl FapFileSource {
    /// A source playing `sequence`.
    pub fn new(sequence: FapSequence, sampling: Sampling) -> FapFileSource {
        FapFileSource::named(sequence, sampling, "the FAP file")
    }

    /// A source playing `sequence`, read from `file` (named in its notices).
    pub(crate) fn named(sequence: FapSequence, sampling: Sampling, file: &str) -> FapFileSource {
        let notices = sequence.ignored.notices(file);
        FapFileSource {
            sequence,
            sampling,
            notices,
        }
    }
}

impl AnimationSource for FapFileSource {
    fn timing(&self) -> SourceTiming {
        timing(&self.sequence.header)
    }

    fn sample(&mut self, time: f64, state: &mut FaceState) -> Result<(), SourceError> {
        let frames = &self.sequence.frames;
        if frames.is_empty() {
            return Ok(());
        }
        let (k, fraction) = frame_position(time, self.sequence.header.fps, frames.len());
        sample_between(
            &frames[k],
            frames.get(k + 1),
            fraction,
            self.sampling,
            &mut state.faps,
        );
        Ok(())
    }

    fn notices(&mut self) -> Vec<String> {
        std::mem::take(&mut self.notices)
    }
}

fn timing(header: &FapHeader) -> SourceTiming {
    SourceTiming {
        duration: Some(header.duration()),
        frame_rate: Some(header.fps),
    }
}

/// A FAP stream read as it plays.
pub(crate) struct FapStreamSource<R> {
    reader: FapReader<R>,
    /// Frames `first` and `first + 1` (when read), and the next record read past them.
    window: [FapFrame; 2],
    first: usize,
    read_up_to: usize,
    pending: Option<FapRecord>,
    ended: bool,
    /// What the stream held and was not played has been said (once it ended).
    told_ignored: bool,
    sampling: Sampling,
}

impl<R: BufRead> FapStreamSource<R> {
    /// A source reading `reader` (its header already read).
    pub(crate) fn new(reader: FapReader<R>, sampling: Sampling) -> FapStreamSource<R> {
        FapStreamSource {
            reader,
            window: [FapFrame::new(), FapFrame::new()],
            first: 0,
            read_up_to: 0,
            pending: None,
            ended: false,
            told_ignored: false,
            sampling,
        }
    }

    /// The frame `index` as the stream has it: the record of that index, or empty when the
    /// stream skips it. Reads until a record of a later index is seen.
    fn frame(&mut self, index: usize) -> Result<FapFrame, SourceError> {
        while !self.ended
            && self
                .pending
                .as_ref()
                .is_none_or(|r| (r.index as usize) < index)
        {
            match self.reader.next() {
                Some(record) => self.pending = Some(record.map_err(input_error)?),
                None => self.ended = true,
            }
        }
        match self.pending.take() {
            Some(record) if record.index as usize == index => Ok(record.frame),
            other => {
                self.pending = other;
                Ok(FapFrame::new())
            }
        }
    }

    /// Moves the window so it starts at frame `index` (never backward).
    fn advance_to(&mut self, index: usize) -> Result<(), SourceError> {
        if index < self.first {
            return Err(SourceError::Unsupported(format!(
                "a FAP stream cannot go back (from frame {} to frame {index})",
                self.first
            )));
        }
        if self.read_up_to == 0 {
            self.window[0] = self.frame(0)?;
            self.window[1] = self.frame(1)?;
            self.read_up_to = 2;
        }
        while self.first < index {
            self.first += 1;
            self.window.swap(0, 1);
            self.window[1] = self.frame(self.first + 1)?;
            self.read_up_to = self.first + 2;
        }
        Ok(())
    }
}

impl<R: BufRead + Send> AnimationSource for FapStreamSource<R> {
    fn timing(&self) -> SourceTiming {
        timing(self.reader.header())
    }

    fn sample(&mut self, time: f64, state: &mut FaceState) -> Result<(), SourceError> {
        let header = self.reader.header();
        let frames = header.frame_count as usize;
        if frames == 0 {
            return Ok(());
        }
        let (k, fraction) = frame_position(time, header.fps, frames);
        self.advance_to(k)?;
        let next = (k + 1 < frames).then_some(&self.window[1]);
        sample_between(
            &self.window[0],
            next,
            fraction,
            self.sampling,
            &mut state.faps,
        );
        Ok(())
    }

    fn seek(&mut self, time: f64) -> Result<(), SourceError> {
        let header = self.reader.header();
        let (k, _) = frame_position(time, header.fps, header.frame_count as usize);
        self.advance_to(k)
    }

    fn notices(&mut self) -> Vec<String> {
        if !self.ended || std::mem::replace(&mut self.told_ignored, true) {
            return Vec::new();
        }
        self.reader.ignored().notices(self.reader.file())
    }
}

fn input_error(e: FapError) -> SourceError {
    SourceError::Input(e.to_string())
}

/// Params of the `fap` source.
#[derive(Deserialize, Default, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
struct FapParams {
    file: String,
    sampling: Sampling,
}

/// The `fap` source: a FAP file, or `-` for standard input.
pub(crate) struct FapSourceFactory;

impl SourceFactory for FapSourceFactory {
    fn info(&self) -> PluginInfo {
        PluginInfo::new(
            "fap",
            env!("CARGO_PKG_VERSION"),
            "an MPEG-4 FAP file or stream (`-` is standard input), FAP 1 and FAP 2 included",
        )
        .param(
            "file",
            "\"\"",
            "the .fap file; `-` reads standard input as a stream",
        )
        .param("sampling", "Hold", "between frames: Hold or Linear")
    }

    fn create(
        &self,
        params: Option<&str>,
        _context: &SourceContext,
    ) -> Result<Box<dyn AnimationSource>, SourceError> {
        let params: FapParams = parse_params(params)?;
        open_fap(&params.file, params.sampling)
    }
}

/// A FAP source for a file, or for standard input when `file` is `-`.
pub fn open_fap(file: &str, sampling: Sampling) -> Result<Box<dyn AnimationSource>, SourceError> {
    match file {
        "" => Err(SourceError::param(
            "file",
            "name a .fap file, or `-` for standard input",
        )),
        "-" => {
            let stdin = std::io::BufReader::new(std::io::stdin());
            let reader = FapReader::new(stdin, "<stdin>").map_err(input_error)?;
            Ok(Box::new(FapStreamSource::new(reader, sampling)))
        }
        path => {
            let sequence = FapSequence::read_file(Path::new(path)).map_err(input_error)?;
            Ok(Box::new(FapFileSource::named(sequence, sampling, path)))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_listed_param_defaults_are_the_defaults_fapparams() {
        let info = FapSourceFactory.info();
        assert_eq!(
            xface_plugin_api::testing::check_param_defaults::<FapParams>(&info),
            Ok(())
        );
    }
    use xface_plugin_api::FapId;

    const FILE: &str = "2.1 test 10 4\n0 0 1 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\n0 100\n0 0 1 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\n1 200\n0 0 1 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\n3 400\n";

    fn jaw(source: &mut dyn AnimationSource, t: f64) -> Option<f32> {
        let mut state = FaceState::new();
        source.sample(t, &mut state).unwrap();
        state.faps.get(FapId::new(3).unwrap())
    }

    #[test]
    fn a_stream_samples_like_the_file() {
        for sampling in [Sampling::Hold, Sampling::Linear] {
            let reader = FapReader::new(FILE.as_bytes(), "t").unwrap();
            let mut stream = FapStreamSource::new(reader, sampling);
            let reader = FapReader::new(FILE.as_bytes(), "t").unwrap();
            let mut file = FapFileSource::new(FapSequence::read(reader).unwrap(), sampling);
            for i in 0..=50 {
                let t = f64::from(i) * 0.01;
                assert_eq!(
                    jaw(&mut stream, t),
                    jaw(&mut file, t),
                    "{sampling:?} at {t}"
                );
            }
        }
        let reader = FapReader::new(FILE.as_bytes(), "t").unwrap();
        let mut file = FapFileSource::new(FapSequence::read(reader).unwrap(), Sampling::Linear);
        assert_eq!(jaw(&mut file, 0.05), Some(150.0));
        assert_eq!(jaw(&mut file, 0.1), Some(200.0));
        // Frame 2 is missing from the file: no FAP, so nothing to interpolate toward.
        assert_eq!(jaw(&mut file, 0.15), Some(200.0));
        assert_eq!(jaw(&mut file, 0.2), None);
        assert_eq!(
            jaw(&mut file, 9.0),
            Some(400.0),
            "past the end: the last frame"
        );
    }

    #[test]
    fn a_stream_cannot_go_back() {
        let reader = FapReader::new(FILE.as_bytes(), "t").unwrap();
        let mut stream = FapStreamSource::new(reader, Sampling::Hold);
        jaw(&mut stream, 0.3);
        let err = stream.sample(0.0, &mut FaceState::new()).unwrap_err();
        assert_eq!(
            err.to_string(),
            "a FAP stream cannot go back (from frame 3 to frame 0)"
        );
    }

    #[test]
    fn frame_times_give_their_frames_exactly() {
        for k in 0..1000 {
            let t = k as f64 / 29.97;
            assert_eq!(frame_position(t, 29.97, 2000), (k, 0.0));
        }
    }
}
