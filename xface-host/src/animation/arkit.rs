//! Blendshape takes from CSV, as face-capture apps export them: Live Link Face's ARKit takes
//! (a `Timecode` column, `BlendshapeCount` or `BlendShapeCount`, one column per blendshape:
//! `EyeBlinkLeft`, `JawOpen`, …, then `HeadYaw`/`HeadPitch`/`HeadRoll` and
//! `LeftEyeYaw`/`…Pitch`/`…Roll`, `RightEye…`) and MediaPipe's face blendshapes (camelCase
//! category names, `_neutral` among them). Blendshape columns drive the face's morph targets of
//! the same names, ignoring case; a blendshape the face has no target of drives FAPs through the
//! retargeting table ([`super::retarget`]), so a take moves any FAP face (with
//! [`Retarget::Fap`], every blendshape of the table does, to compare with the face's own).
//!
//! Head and eye angles are the app's radians, read as turns about ARKit's face axes (which are
//! MPEG-4's) and converted by [`crate::mpeg4::angles`]: the head drives FAPs 48–50 and the eyes
//! 23–26 on every face, so a face with eyeballs looks where the take looks; MPEG-4 has no eye
//! roll, so `…EyeRoll` drives nothing.
//!
//! The first column is the time: `HH:MM:SS:FF[.sub]` timecodes at the capture's frame rate, or
//! seconds; a column named `…_ms` or `…(ms)` holds milliseconds, `…_us` microseconds, and
//! `frame` frame numbers at the frame rate. Times count from the first row; between rows the
//! weights interpolate linearly. When the app loses the face it writes a row of the timecode
//! alone (`timecode,0`): such rows hold the last tracked pose and are counted in one notice.
//! Columns that match nothing are reported once.

use std::path::Path;

use serde::Deserialize;
use xface_plugin_api::{
    AnimationSource, FaceState, FapId, PluginInfo, SourceContext, SourceError, SourceFactory,
    SourceTiming, parse_params,
};

use super::retarget::{Retarget, RetargetTable};
use crate::mpeg4::angles::{Eye, Turn, eye_faps, head_faps};

/// One of a turn's angles.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Angle {
    Yaw,
    Pitch,
    Roll,
}

/// What a CSV column drives.
#[derive(Clone, Debug, PartialEq)]
enum Column {
    Target(String),
    /// FAP values at a weight of 1, from the retargeting table.
    Faps(Vec<(FapId, f32)>),
    /// An angle of the head's turn, in radians.
    Head(Angle),
    /// An angle of an eye's turn, in radians.
    Eye(Eye, Angle),
}

/// The head and eye column of a name (`HeadYaw`, `LeftEyePitch`, …), ignoring case.
fn angle_column(name: &str) -> Option<Column> {
    let name = name.to_ascii_lowercase();
    let (part, angle) = [
        ("yaw", Angle::Yaw),
        ("pitch", Angle::Pitch),
        ("roll", Angle::Roll),
    ]
    .into_iter()
    .find_map(|(suffix, angle)| {
        name.strip_suffix(suffix)
            .map(|part| (part.to_owned(), angle))
    })?;
    match part.as_str() {
        "head" => Some(Column::Head(angle)),
        "lefteye" => Some(Column::Eye(Eye::Left, angle)),
        "righteye" => Some(Column::Eye(Eye::Right, angle)),
        _ => None,
    }
}

/// Columns that describe a row rather than drive the face: the apps' blendshape count and
/// MediaPipe's `_neutral` (the weight of no expression).
fn is_metadata(name: &str) -> bool {
    matches!(
        name.to_ascii_lowercase().as_str(),
        "blendshapecount" | "_neutral" | "neutral"
    )
}

/// The unit of the time column, from its name.
#[derive(Clone, Copy, Debug, PartialEq)]
enum TimeUnit {
    /// `HH:MM:SS:FF[.sub]` at the frame rate, or seconds.
    Timecode,
    Milliseconds,
    Microseconds,
    /// Frame numbers at the frame rate.
    Frames,
}

impl TimeUnit {
    fn of_header(name: &str) -> TimeUnit {
        let name = name.trim().to_ascii_lowercase().replace(' ', "");
        if name.ends_with("_ms") || name.ends_with("(ms)") {
            TimeUnit::Milliseconds
        } else if name.ends_with("_us") || name.ends_with("(us)") {
            TimeUnit::Microseconds
        } else if matches!(name.as_str(), "frame" | "frame_index" | "frameindex") {
            TimeUnit::Frames
        } else {
            TimeUnit::Timecode
        }
    }

    fn seconds(self, text: &str, frame_rate: f64) -> Option<f64> {
        let number = |s: &str| s.parse::<f64>().ok().filter(|v| v.is_finite() && *v >= 0.0);
        match self {
            TimeUnit::Timecode => timecode(text, frame_rate),
            TimeUnit::Milliseconds => number(text).map(|ms| ms / 1e3),
            TimeUnit::Microseconds => number(text).map(|us| us / 1e6),
            TimeUnit::Frames => number(text).map(|frame| frame / frame_rate),
        }
    }

    fn expected(self) -> &'static str {
        match self {
            TimeUnit::Timecode => "a timecode HH:MM:SS:FF[.sub] or seconds",
            TimeUnit::Milliseconds => "a time in milliseconds",
            TimeUnit::Microseconds => "a time in microseconds",
            TimeUnit::Frames => "a frame number",
        }
    }
}

/// A blendshape take.
pub struct ArkitSource {
    columns: Vec<Column>,
    /// The header of each column in `columns`.
    names: Vec<String>,
    times: Vec<f64>,
    /// Row-major values, one row per time.
    values: Vec<f32>,
    notices: Vec<String>,
}

impl ArkitSource {
    /// Reads a CSV take; `frame_rate` reads the frame field of `HH:MM:SS:FF` timecodes.
    /// Blendshapes the face has no target of are retargeted through FAPs ([`Retarget::Auto`]).
    pub fn read(
        path: &Path,
        frame_rate: f64,
        context: &SourceContext,
    ) -> Result<ArkitSource, SourceError> {
        ArkitSource::read_retargeted(path, frame_rate, context, Retarget::Auto)
    }

    /// [`ArkitSource::read`], choosing how blendshapes are retargeted.
    pub(crate) fn read_retargeted(
        path: &Path,
        frame_rate: f64,
        context: &SourceContext,
        retarget: Retarget,
    ) -> Result<ArkitSource, SourceError> {
        let file = path.display().to_string();
        let bytes = crate::files::read_input(path)
            .map_err(|e| SourceError::Input(format!("{file}: {e}")))?;
        ArkitSource::parse_retargeted(&bytes, &file, frame_rate, context, retarget)
    }

    /// Parses a CSV take's bytes; `file` names it in messages.
    pub fn parse(
        bytes: &[u8],
        file: &str,
        frame_rate: f64,
        context: &SourceContext,
    ) -> Result<ArkitSource, SourceError> {
        ArkitSource::parse_retargeted(bytes, file, frame_rate, context, Retarget::Auto)
    }

    /// [`ArkitSource::parse`], choosing how blendshapes are retargeted.
    fn parse_retargeted(
        bytes: &[u8],
        file: &str,
        frame_rate: f64,
        context: &SourceContext,
        retarget: Retarget,
    ) -> Result<ArkitSource, SourceError> {
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .flexible(true)
            .from_reader(bytes);
        let headers = reader
            .headers()
            .map_err(|e| SourceError::Input(format!("{file}: {e}")))?
            .clone();
        let unit = TimeUnit::of_header(headers.get(0).unwrap_or(""));
        let mut columns = Vec::new();
        let mut used = Vec::new();
        let mut names = Vec::new();
        let mut ignored = Vec::new();
        let mut retargeted = Vec::new();
        for (i, header) in headers.iter().enumerate().skip(1) {
            if is_metadata(header) {
                continue;
            }
            let target = context
                .morph_targets
                .iter()
                .find(|t| t.eq_ignore_ascii_case(header))
                .filter(|_| retarget == Retarget::Auto);
            let table = RetargetTable::builtin().faps(header);
            match (angle_column(header), target, table) {
                (Some(Column::Eye(_, Angle::Roll)), _, _) => {
                    ignored.push(format!("{header} (MPEG-4 has no eye roll)"));
                    continue;
                }
                (Some(column), _, _) => columns.push(column),
                (None, Some(t), _) => columns.push(Column::Target(t.clone())),
                (None, None, Some(faps)) => {
                    retargeted.push(header.to_owned());
                    columns.push(Column::Faps(faps));
                }
                (None, None, None) => {
                    ignored.push(header.to_owned());
                    continue;
                }
            }
            used.push(i);
            names.push(header.to_owned());
        }
        let mut notices = Vec::new();
        if !retargeted.is_empty() {
            notices.push(format!(
                "{file}: {} blendshape(s) drive FAPs through the retargeting table ({}): {}",
                retargeted.len(),
                crate::animation::retarget::TABLE_FILE,
                retargeted.join(", ")
            ));
        }
        if !ignored.is_empty() {
            notices.push(format!(
                "{file}: columns that drive nothing on this face: {}",
                ignored.join(", ")
            ));
        }
        let (mut times, mut values) = (Vec::new(), Vec::new());
        let mut untracked = 0usize;
        for (row, record) in reader.records().enumerate() {
            let line = row + 2;
            let record = record.map_err(|e| SourceError::Input(format!("{file}: {e}")))?;
            if record.len() > headers.len() {
                return Err(SourceError::Input(format!(
                    "{file}:{line}: expected at most {} fields (as the header has), found {}",
                    headers.len(),
                    record.len()
                )));
            }
            let stamp = record.get(0).unwrap_or("");
            let time = unit.seconds(stamp, frame_rate).ok_or_else(|| {
                SourceError::Input(format!(
                    "{file}:{line}: expected {}, found `{stamp}`",
                    unit.expected()
                ))
            })?;
            if let Some(&previous) = times.last()
                && time < previous
            {
                return Err(SourceError::Input(format!(
                    "{file}:{line}: timecode `{stamp}` goes back in time"
                )));
            }
            times.push(time);
            // A row cut short is the app's "no face tracked": it holds the last pose.
            if record.len() < headers.len() {
                untracked += 1;
                let held = values.len().checked_sub(used.len());
                for k in 0..used.len() {
                    let value = held.map_or(0.0, |start| values[start + k]);
                    values.push(value);
                }
                continue;
            }
            for &i in &used {
                let text = record.get(i).unwrap_or("");
                let value: f32 = text
                    .parse()
                    .ok()
                    .filter(|v: &f32| v.is_finite())
                    .ok_or_else(|| {
                        SourceError::Input(format!(
                            "{file}:{line}: column `{}`: expected a number, found `{text}`",
                            &headers[i]
                        ))
                    })?;
                values.push(value);
            }
        }
        if untracked > 0 {
            notices.push(format!(
                "{file}: {untracked} row(s) without a tracked face (fewer fields than the header) hold the last tracked pose"
            ));
        }
        if let Some(&first) = times.first() {
            times.iter_mut().for_each(|t| *t -= first);
        }
        Ok(ArkitSource {
            columns,
            names,
            times,
            values,
            notices,
        })
    }
}

impl ArkitSource {
    /// The take as read: the headers of the columns it plays (blendshapes, head and eye
    /// angles, in file order), each row's time in seconds from 0, and the values row-major
    /// (row `r`'s column `c` at `r · columns + c`; a row without a tracked face holds the last
    /// tracked one).
    pub fn table(&self) -> (&[String], &[f64], &[f32]) {
        (&self.names, &self.times, &self.values)
    }
}

/// Seconds of a `HH:MM:SS:FF[.sub]` timecode at `frame_rate`, or of plain seconds.
fn timecode(text: &str, frame_rate: f64) -> Option<f64> {
    let parts: Vec<&str> = text.split(':').collect();
    let number = |s: &str| s.parse::<f64>().ok().filter(|v| v.is_finite() && *v >= 0.0);
    match parts.as_slice() {
        [seconds] => number(seconds),
        [h, m, s, f] => {
            Some(number(h)? * 3600.0 + number(m)? * 60.0 + number(s)? + number(f)? / frame_rate)
        }
        _ => None,
    }
}

impl AnimationSource for ArkitSource {
    fn timing(&self) -> SourceTiming {
        let duration = self.times.last().copied();
        let frame_rate = (self.times.len() > 1)
            .then(|| (self.times.len() - 1) as f64 / duration.unwrap_or(0.0))
            .filter(|r| r.is_finite());
        SourceTiming {
            duration,
            frame_rate,
        }
    }

    fn sample(&mut self, time: f64, state: &mut FaceState) -> Result<(), SourceError> {
        if self.times.is_empty() {
            return Ok(());
        }
        let n = self.columns.len();
        let after = self.times.partition_point(|&t| t <= time);
        let (a, b, f) = match after {
            0 => (0, 0, 0.0),
            i if i >= self.times.len() => (i - 1, i - 1, 0.0),
            i => {
                let (t0, t1) = (self.times[i - 1], self.times[i]);
                (i - 1, i, ((time - t0) / (t1 - t0)) as f32)
            }
        };
        let mut head = Turn::default();
        let mut eyes = [(Turn::default(), false); 2];
        let mut head_angles = [false; 3];
        for (c, column) in self.columns.iter().enumerate() {
            let (va, vb) = (self.values[a * n + c], self.values[b * n + c]);
            let value = va + (vb - va) * f;
            match column {
                Column::Target(name) => state.add_weight(name, value),
                Column::Faps(faps) => {
                    for &(fap, at_one) in faps {
                        let sum = state.faps.value_or_zero(fap) + value * at_one;
                        state.faps.set(fap, sum);
                    }
                }
                Column::Head(angle) => {
                    head_angles[*angle as usize] = true;
                    set_angle(&mut head, *angle, value);
                }
                Column::Eye(eye, angle) => {
                    let (turn, used) = &mut eyes[*eye as usize];
                    *used = true;
                    set_angle(turn, *angle, value);
                }
            }
        }
        // Only the FAPs the take has columns for are set: a take without head angles leaves
        // the head to the other layers.
        let present = [Angle::Pitch, Angle::Yaw, Angle::Roll].map(|a| head_angles[a as usize]);
        for ((fap, value), present) in head_faps(head).into_iter().zip(present) {
            if present {
                state.faps.set(fap, value);
            }
        }
        for (eye, (turn, used)) in [Eye::Left, Eye::Right].into_iter().zip(eyes) {
            if used {
                for (fap, value) in eye_faps(eye, turn.yaw, turn.pitch) {
                    state.faps.set(fap, value);
                }
            }
        }
        Ok(())
    }

    fn notices(&mut self) -> Vec<String> {
        std::mem::take(&mut self.notices)
    }
}

fn set_angle(turn: &mut Turn, angle: Angle, radians: f32) {
    let radians = f64::from(radians);
    match angle {
        Angle::Yaw => turn.yaw = radians,
        Angle::Pitch => turn.pitch = radians,
        Angle::Roll => turn.roll = radians,
    }
}

/// Params of the `arkit` source.
#[derive(Deserialize, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
struct ArkitParams {
    file: String,
    frame_rate: f64,
    retarget: String,
}

impl Default for ArkitParams {
    fn default() -> Self {
        ArkitParams {
            file: String::new(),
            frame_rate: 60.0,
            retarget: "auto".to_owned(),
        }
    }
}

/// The `arkit` source.
pub(crate) struct ArkitSourceFactory;

impl SourceFactory for ArkitSourceFactory {
    fn info(&self) -> PluginInfo {
        PluginInfo::new(
            "arkit",
            env!("CARGO_PKG_VERSION"),
            "ARKit blendshape weights per frame from a face-capture CSV, onto morph targets of the same names",
        )
        .param("file", "\"\"", "the CSV take")
        .param("frame_rate", "60.0", "frames per second of its HH:MM:SS:FF timecodes")
        .param(
            "retarget",
            "\"auto\"",
            "\"auto\": the face's targets of the blendshapes' names, the FAP table for the rest; \"fap\": the FAP table for all",
        )
    }

    fn create(
        &self,
        params: Option<&str>,
        context: &SourceContext,
    ) -> Result<Box<dyn AnimationSource>, SourceError> {
        let p: ArkitParams = parse_params(params)?;
        if p.file.is_empty() {
            return Err(SourceError::param("file", "name a CSV file"));
        }
        if p.frame_rate.is_nan() || p.frame_rate <= 0.0 {
            return Err(SourceError::param("frame_rate", "must be above 0"));
        }
        let retarget = match p.retarget.as_str() {
            "auto" => Retarget::Auto,
            "fap" => Retarget::Fap,
            other => {
                return Err(SourceError::param(
                    "retarget",
                    format!("expected \"auto\" or \"fap\", found \"{other}\""),
                ));
            }
        };
        Ok(Box::new(ArkitSource::read_retargeted(
            Path::new(&p.file),
            p.frame_rate,
            context,
            retarget,
        )?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use xface_plugin_api::FapId;

    #[test]
    fn the_listed_param_defaults_are_the_defaults_arkitparams() {
        let info = ArkitSourceFactory.info();
        assert_eq!(
            xface_plugin_api::testing::check_param_defaults::<ArkitParams>(&info),
            Ok(())
        );
    }

    #[test]
    fn timecodes_read_at_the_frame_rate() {
        assert_eq!(timecode("00:00:01:30", 60.0), Some(1.5));
        assert_eq!(timecode("01:02:03:06.5", 25.0), Some(3723.26));
        assert_eq!(timecode("2.25", 60.0), Some(2.25));
        assert_eq!(timecode("1:2", 60.0), None);
        assert_eq!(timecode("x", 60.0), None);
    }

    #[test]
    fn a_take_interpolates_and_reports_what_it_ignores() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("take.csv");
        std::fs::write(
            &path,
            "Timecode,BlendShapeCount,JawOpen,EyeBlinkLeft,HeadYaw,Frown\n\
             10:00:00:00.0,61,0.0,1.0,0.1,0\n10:00:00:30.0,61,0.5,0.0,0.0,0\n",
        )
        .unwrap();
        let context = SourceContext {
            morph_targets: vec!["jawOpen".into(), "eyeBlinkLeft".into()],
            ..SourceContext::default()
        };
        let mut take = ArkitSource::read(&path, 60.0, &context).unwrap();
        assert_eq!(take.timing().duration, Some(0.5));
        let mut state = FaceState::new();
        take.sample(0.25, &mut state).unwrap();
        assert_eq!(state.weight("jawOpen"), 0.25);
        assert_eq!(state.weight("eyeBlinkLeft"), 0.5);
        let yaw = state.faps.get(FapId::new(49).unwrap()).unwrap();
        assert!((yaw - 5000.0).abs() < 0.1, "{yaw}");
        assert_eq!(
            take.notices(),
            [format!(
                "{}: columns that drive nothing on this face: Frown",
                path.display()
            )]
        );
        std::fs::write(&path, "Timecode,JawOpen\n00:00:00:00,abc\n").unwrap();
        let err = ArkitSource::read(&path, 60.0, &context).err().unwrap();
        assert_eq!(
            err.to_string(),
            format!(
                "{}:2: column `JawOpen`: expected a number, found `abc`",
                path.display()
            )
        );
    }

    fn context() -> SourceContext {
        SourceContext {
            morph_targets: vec!["jawOpen".into()],
            ..SourceContext::default()
        }
    }

    #[test]
    fn rows_without_tracking_hold_the_last_pose_with_one_notice() {
        let text = "Timecode,BlendshapeCount,JawOpen,HeadPitch\n\
                    00:00:00:00,61,0.2,0.0\n00:00:00:01,0\n00:00:00:02,0\n00:00:00:03,61,0.6,0.1\n";
        let mut take = ArkitSource::parse(text.as_bytes(), "t.csv", 60.0, &context()).unwrap();
        let mut state = FaceState::new();
        take.sample(2.0 / 60.0, &mut state).unwrap();
        assert_eq!(state.weight("jawOpen"), 0.2, "held while untracked");
        let mut state = FaceState::new();
        take.sample(2.5 / 60.0, &mut state).unwrap();
        assert!((state.weight("jawOpen") - 0.4).abs() < 1e-6);
        assert_eq!(
            take.notices(),
            [
                "t.csv: 2 row(s) without a tracked face (fewer fields than the header) hold the last tracked pose"
            ]
        );
        let long = "Timecode,JawOpen\n0,0.5,7\n";
        let err = ArkitSource::parse(long.as_bytes(), "t.csv", 60.0, &context())
            .err()
            .unwrap();
        assert_eq!(
            err.to_string(),
            "t.csv:2: expected at most 2 fields (as the header has), found 3"
        );
    }

    #[test]
    fn eye_angles_drive_the_eyeball_faps_and_eye_roll_nothing() {
        let text = "Timecode,LeftEyeYaw,LeftEyePitch,LeftEyeRoll,RightEyeYaw,RightEyePitch\n\
                    0,0.1,-0.05,0.3,0.1,-0.05\n";
        let mut take = ArkitSource::parse(text.as_bytes(), "t.csv", 60.0, &context()).unwrap();
        let mut state = FaceState::new();
        take.sample(0.0, &mut state).unwrap();
        let fap = |n| state.faps.get(xface_plugin_api::FapId::new(n).unwrap());
        assert_eq!([fap(23), fap(24)], [Some(10_000.0), Some(10_000.0)]);
        assert_eq!([fap(25), fap(26)], [Some(-5_000.0), Some(-5_000.0)]);
        assert_eq!(fap(48), None, "no head columns: the head is left alone");
        assert_eq!(
            take.notices(),
            [
                "t.csv: columns that drive nothing on this face: LeftEyeRoll (MPEG-4 has no eye roll)"
            ]
        );
    }

    #[test]
    fn mediapipe_blendshapes_with_millisecond_times() {
        let text = "timestamp_ms,_neutral,jawOpen\n1000,0.9,0.1\n1040,0.5,0.5\n";
        let mut take = ArkitSource::parse(text.as_bytes(), "t.csv", 60.0, &context()).unwrap();
        assert!((take.timing().duration.unwrap() - 0.04).abs() < 1e-12);
        let mut state = FaceState::new();
        take.sample(0.02, &mut state).unwrap();
        assert!((state.weight("jawOpen") - 0.3).abs() < 1e-6);
        assert!(
            take.notices().is_empty(),
            "_neutral is known and drives nothing"
        );
        let bad = "timestamp_ms,jawOpen\n00:00:01:00,0.1\n";
        let err = ArkitSource::parse(bad.as_bytes(), "t.csv", 60.0, &context())
            .err()
            .unwrap();
        assert_eq!(
            err.to_string(),
            "t.csv:2: expected a time in milliseconds, found `00:00:01:00`"
        );
    }
}
