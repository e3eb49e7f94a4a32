//! ARKit blendshape streams from CSV, as face-capture apps export them: a timecode column, then
//! one column per blendshape (`EyeBlinkLeft`, `JawOpen`, …; names match the face's morph
//! targets ignoring case), optionally `HeadYaw`/`HeadPitch`/`HeadRoll` in radians (played as
//! FAPs 49/48/50). Timecodes are `HH:MM:SS:FF[.sub]` at the capture's frame rate, or plain
//! seconds; times count from the first row. Between rows the weights interpolate linearly.
//! Columns that match nothing (e.g. `BlendShapeCount`, eye angles) are reported once.

use std::path::Path;

use serde::Deserialize;
use xface_plugin_api::{
    AnimationSource, FaceState, FapId, PluginInfo, SourceContext, SourceError, SourceFactory,
    SourceTiming, parse_params,
};

/// What a CSV column drives.
#[derive(Clone, Debug, PartialEq)]
enum Column {
    Target(String),
    /// A head angle in radians, as this FAP (AU = 1e-5 rad).
    Head(FapId),
}

/// A blendshape take.
pub struct ArkitSource {
    columns: Vec<Column>,
    times: Vec<f64>,
    /// Row-major values, one row per time.
    values: Vec<f32>,
    notices: Vec<String>,
}

impl ArkitSource {
    /// Reads a CSV take; `frame_rate` reads the frame field of `HH:MM:SS:FF` timecodes.
    pub fn read(
        path: &Path,
        frame_rate: f64,
        context: &SourceContext,
    ) -> Result<ArkitSource, SourceError> {
        let file = path.display().to_string();
        let bytes = crate::files::read_input(path)
            .map_err(|e| SourceError::Input(format!("{file}: {e}")))?;
        ArkitSource::parse(&bytes, &file, frame_rate, context)
    }

    /// Parses a CSV take's bytes; `file` names it in messages.
    pub fn parse(
        bytes: &[u8],
        file: &str,
        frame_rate: f64,
        context: &SourceContext,
    ) -> Result<ArkitSource, SourceError> {
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_reader(bytes);
        let headers = reader
            .headers()
            .map_err(|e| SourceError::Input(format!("{file}: {e}")))?
            .clone();
        let mut columns = Vec::new();
        let mut used = Vec::new();
        let mut ignored = Vec::new();
        for (i, header) in headers.iter().enumerate().skip(1) {
            let head = match header.to_ascii_lowercase().as_str() {
                "headyaw" => FapId::new(49),
                "headpitch" => FapId::new(48),
                "headroll" => FapId::new(50),
                _ => None,
            };
            let target = context
                .morph_targets
                .iter()
                .find(|t| t.eq_ignore_ascii_case(header));
            match (head, target) {
                (Some(fap), _) => columns.push(Column::Head(fap)),
                (None, Some(t)) => columns.push(Column::Target(t.clone())),
                (None, None) => {
                    ignored.push(header.to_owned());
                    continue;
                }
            }
            used.push(i);
        }
        let mut notices = Vec::new();
        if !ignored.is_empty() {
            notices.push(format!(
                "{file}: columns that drive nothing on this face: {}",
                ignored.join(", ")
            ));
        }
        let (mut times, mut values) = (Vec::new(), Vec::new());
        for (row, record) in reader.records().enumerate() {
            let line = row + 2;
            let record = record.map_err(|e| SourceError::Input(format!("{file}: {e}")))?;
            let stamp = record.get(0).unwrap_or("");
            let time = timecode(stamp, frame_rate).ok_or_else(|| {
                SourceError::Input(format!(
                    "{file}:{line}: expected a timecode HH:MM:SS:FF[.sub] or seconds, found `{stamp}`"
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
        if let Some(&first) = times.first() {
            times.iter_mut().for_each(|t| *t -= first);
        }
        Ok(ArkitSource {
            columns,
            times,
            values,
            notices,
        })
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
        for (c, column) in self.columns.iter().enumerate() {
            let (va, vb) = (self.values[a * n + c], self.values[b * n + c]);
            let value = va + (vb - va) * f;
            match column {
                Column::Target(name) => state.add_weight(name, value),
                Column::Head(fap) => state.faps.set(*fap, value / 1e-5),
            }
        }
        Ok(())
    }

    fn notices(&mut self) -> Vec<String> {
        std::mem::take(&mut self.notices)
    }
}

/// Params of the `arkit` source.
#[derive(Deserialize, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
struct ArkitParams {
    file: String,
    frame_rate: f64,
}

impl Default for ArkitParams {
    fn default() -> Self {
        ArkitParams {
            file: String::new(),
            frame_rate: 60.0,
        }
    }
}

/// The `arkit` source.
pub struct ArkitSourceFactory;

impl SourceFactory for ArkitSourceFactory {
    fn info(&self) -> PluginInfo {
        PluginInfo::new(
            "arkit",
            env!("CARGO_PKG_VERSION"),
            "ARKit blendshape weights per frame from a face-capture CSV, onto morph targets of the same names",
        )
        .param("file", "\"\"", "the CSV take")
        .param("frame_rate", "60.0", "frames per second of its HH:MM:SS:FF timecodes")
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
        Ok(Box::new(ArkitSource::read(
            Path::new(&p.file),
            p.frame_rate,
            context,
        )?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
            "Timecode,BlendShapeCount,JawOpen,EyeBlinkLeft,HeadYaw\n\
             10:00:00:00.0,61,0.0,1.0,0.1\n10:00:00:30.0,61,0.5,0.0,0.0\n",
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
                "{}: columns that drive nothing on this face: BlendShapeCount",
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
}
