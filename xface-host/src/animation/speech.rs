//! Speech and scripts as sources: phoneme files through the face's phoneme tables, and Xface
//! `.anim` scripts into the keyframe blender.

use std::collections::BTreeSet;
use std::path::Path;

use serde::Deserialize;
use xface_plugin_api::{
    AnimationSource, FapId, PhonemeMap, PluginInfo, SourceContext, SourceError, SourceFactory,
    parse_params,
};

use super::keyframes::{Channel, Shape, Timeline};
use super::lipsync::{LipSync, LipSyncOptions};
use crate::formats::anim::{AnimCommand, read_anim};
use crate::formats::phonemes::{
    PhonemeFormat, PhonemeTimeline, UnknownFormat, detect_format, detect_format_or_xface,
    read_phonemes,
};
use crate::limits::MAX_TIMELINE_KEYS;
use crate::mpeg4::angles::fap_of_radians;

/// The phoneme table for `language` that suits a timeline: of the tables of that language,
/// the one that knows the most of its symbols; between equals, the one whose phoneme set
/// matches the format (Festival → `festival`, MBROLA → `mbrola…`, Xface `.pho` with numeric
/// symbols → `sapi`), else the first.
pub(crate) fn phoneme_map<'a>(
    context: &'a SourceContext,
    language: &str,
    format: PhonemeFormat,
    timeline: &PhonemeTimeline,
) -> Result<&'a PhonemeMap, SourceError> {
    let candidates: Vec<&PhonemeMap> = context
        .phoneme_maps
        .iter()
        .filter(|m| m.language == language)
        .collect();
    let numeric = timeline
        .phonemes
        .iter()
        .all(|p| p.symbol.chars().all(|c| c.is_ascii_digit()));
    let suits = |m: &PhonemeMap| match format {
        PhonemeFormat::Festival => m.phoneme_set == "festival",
        PhonemeFormat::Mbrola => m.phoneme_set.starts_with("mbrola"),
        PhonemeFormat::Xface => (m.phoneme_set == "sapi") == numeric,
        PhonemeFormat::Seconds | PhonemeFormat::MaryXml | PhonemeFormat::Furhat => false,
    };
    let known = |m: &PhonemeMap| {
        let symbols = timeline.phonemes.iter();
        symbols
            .filter(|p| m.visemes.iter().any(|(s, _)| *s == p.symbol))
            .count()
    };
    // Later maxima win in `max_by_key`: reversed, the first of equals is kept.
    let best = candidates.iter().rev().max_by_key(|m| (known(m), suits(m)));
    if let Some(map) = best {
        return Ok(map);
    }
    let languages: BTreeSet<&str> = context
        .phoneme_maps
        .iter()
        .map(|m| m.language.as_str())
        .collect();
    let known = if languages.is_empty() {
        "the face has no phoneme maps".to_owned()
    } else {
        format!(
            "its languages: {}",
            languages.into_iter().collect::<Vec<_>>().join(", ")
        )
    };
    Err(SourceError::Input(format!(
        "the face has no phoneme map for language `{language}`; {known}"
    )))
}

/// Lip sync for a phoneme timeline through the face's table for `language`; symbols the
/// table lacks, and visemes the face lacks, play Rest and are reported once each in `notices`.
pub fn lipsync(
    timeline: &PhonemeTimeline,
    format: PhonemeFormat,
    language: &str,
    context: &SourceContext,
    options: LipSyncOptions,
    notices: &mut Vec<String>,
) -> Result<LipSync, SourceError> {
    let map = phoneme_map(context, language, format, timeline)?;
    let mut unknown = BTreeSet::new();
    let mut missing = BTreeSet::new();
    let lips = LipSync::new(
        timeline,
        |symbol| {
            let Some((_, viseme)) = map.visemes.iter().find(|(p, _)| p == symbol) else {
                unknown.insert(symbol.to_owned());
                return None;
            };
            if viseme == "Rest" {
                return None;
            }
            if !context.morph_targets.contains(viseme) {
                missing.insert(viseme.clone());
                return None;
            }
            Some(viseme.clone())
        },
        options,
    );
    let table = format!("{language}/{}", map.phoneme_set);
    for symbol in unknown {
        notices.push(format!(
            "phoneme `{symbol}` is not in the {table} table; it plays Rest"
        ));
    }
    for viseme in missing {
        notices.push(format!(
            "the {table} table names viseme `{viseme}`, which the face lacks; it plays Rest"
        ));
    }
    Ok(lips)
}

/// How a phoneme file's format is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum FormatChoice {
    /// As the user named it.
    Named(PhonemeFormat),
    /// Told from the contents; a file that fits several readings is an error naming them.
    #[default]
    Detected,
    /// Told from the contents where no format can be named (a server task, an `.anim`
    /// script): a file that fits several readings is read as Xface's, with a notice.
    DetectedOrXface,
}

/// A phoneme file read.
#[derive(Clone, Debug, PartialEq)]
pub struct PhonemeFile {
    /// Its phonemes.
    pub timeline: PhonemeTimeline,
    /// The format they were read in.
    pub format: PhonemeFormat,
    /// What the user should know about how it was read.
    pub notices: Vec<String>,
}

/// Reads a phoneme file in the format `choice` gives.
pub fn read_phoneme_file(path: &Path, choice: FormatChoice) -> Result<PhonemeFile, SourceError> {
    let text = crate::files::read_input_text(path)
        .map_err(|e| SourceError::Input(format!("{}: {e}", path.display())))?;
    let mut notices = Vec::new();
    let format = match choice {
        FormatChoice::Named(format) => format,
        FormatChoice::Detected => {
            detect_format(Some(path), &text).map_err(|e| SourceError::Input(e.to_string()))?
        }
        FormatChoice::DetectedOrXface => {
            let (format, notice) = detect_format_or_xface(Some(path), &text);
            notices.extend(notice);
            format
        }
    };
    let timeline = read_phonemes(&text, &path.display().to_string(), format)
        .map_err(|e| SourceError::Input(e.to_string()))?;
    Ok(PhonemeFile {
        timeline,
        format,
        notices,
    })
}

/// Params of the `phonemes` source.
#[derive(Deserialize, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
struct PhonemeParams {
    file: String,
    format: String,
    language: String,
    min_hold: f64,
    coarticulation: f64,
    intensity: f32,
}

impl Default for PhonemeParams {
    fn default() -> Self {
        let options = LipSyncOptions::default();
        PhonemeParams {
            file: String::new(),
            format: String::new(),
            language: "english".into(),
            min_hold: options.min_hold,
            coarticulation: options.coarticulation,
            intensity: options.intensity,
        }
    }
}

/// The `phonemes` source: lip sync from a phoneme timing file.
pub(crate) struct PhonemeSourceFactory;

impl SourceFactory for PhonemeSourceFactory {
    fn info(&self) -> PluginInfo {
        let d = PhonemeParams::default();
        PluginInfo::new(
            "phonemes",
            env!("CARGO_PKG_VERSION"),
            "lip sync from phoneme timings (Xface, MBROLA and Greta/MARY .pho, MaryXML, Furhat JSON, Festival segments) through the face's phoneme maps",
        )
        .param("file", "\"\"", "the phoneme file")
        .param("format", "\"\"", "its format (xface, mbrola, seconds, maryxml, furhat, festival); told from the contents when empty")
        .param("language", "\"english\"", "which of the face's phoneme maps")
        .param("min_hold", &d.min_hold.to_string(), "shortest viseme span (s)")
        .param("coarticulation", &d.coarticulation.to_string(), "how far a viseme reaches into its neighbours (s)")
        .param("intensity", &d.intensity.to_string(), "weight of a full viseme")
    }

    fn create(
        &self,
        params: Option<&str>,
        context: &SourceContext,
    ) -> Result<Box<dyn AnimationSource>, SourceError> {
        let p: PhonemeParams = parse_params(params)?;
        if p.file.is_empty() {
            return Err(SourceError::param("file", "name a phoneme file"));
        }
        let options = LipSyncOptions {
            min_hold: p.min_hold,
            coarticulation: p.coarticulation,
            intensity: p.intensity,
        };
        let choice = match p.format.as_str() {
            "" => FormatChoice::Detected,
            name => FormatChoice::Named(
                name.parse()
                    .map_err(|e: UnknownFormat| SourceError::param("format", e.to_string()))?,
            ),
        };
        let timeline =
            phoneme_file_timeline(Path::new(&p.file), choice, &p.language, context, options)?;
        Ok(Box::new(timeline))
    }
}

/// The keyframe timeline of lip sync for a phoneme timeline (what [`lipsync`] reports is in
/// its notices).
pub(crate) fn lipsync_timeline(
    phonemes: &PhonemeTimeline,
    format: PhonemeFormat,
    language: &str,
    context: &SourceContext,
    options: LipSyncOptions,
) -> Result<Timeline, SourceError> {
    let mut notices = Vec::new();
    let lips = lipsync(phonemes, format, language, context, options, &mut notices)?;
    Ok(Timeline {
        speech: vec![(0.0, lips)],
        notices,
        ..Timeline::default()
    })
}

/// The lip-sync timeline of a phoneme file, its format chosen by `choice`; how it was read is
/// in the timeline's notices.
pub(crate) fn phoneme_file_timeline(
    path: &Path,
    choice: FormatChoice,
    language: &str,
    context: &SourceContext,
    options: LipSyncOptions,
) -> Result<Timeline, SourceError> {
    let file = read_phoneme_file(path, choice)?;
    let mut timeline = lipsync_timeline(&file.timeline, file.format, language, context, options)?;
    timeline.notices.splice(0..0, file.notices);
    Ok(timeline)
}

/// Blink timing of `BlinkEyes` (Xface): closed in 50 ms, open again in 150 ms, the first at
/// 1.5 s.
const BLINK_FIRST: f64 = 1.5;
const BLINK_CLOSE: f64 = 0.05;
const BLINK_OPEN: f64 = 0.15;

/// The keyframe timeline of an `.anim` script. Expressions and eye actions ramp in over
/// `d/2` and out over the last `d` but `d/2`, `d = min((end − begin)/4 + 1 ms, 400 ms)`, as
/// Xface times them (Xface jumps to the expression at `begin`; here it ramps). Each command
/// is its own channel, so overlapping commands add.
pub fn anim_timeline(
    path: &Path,
    context: &SourceContext,
    options: LipSyncOptions,
) -> Result<Timeline, SourceError> {
    anim_timeline_confined(path, context, options, &|file| Ok(file.to_owned()))
}

/// [`anim_timeline`] where the phoneme files the script names are found by `resolve` (a
/// server confines them to its folders); its error says why a file may not be read.
pub(crate) fn anim_timeline_confined(
    path: &Path,
    context: &SourceContext,
    options: LipSyncOptions,
    find_file: &dyn Fn(&Path) -> Result<std::path::PathBuf, String>,
) -> Result<Timeline, SourceError> {
    let text = crate::files::read_input_text(path)
        .map_err(|e| SourceError::Input(format!("{}: {e}", path.display())))?;
    let script = read_anim(&text, path).map_err(|e| SourceError::Input(e.to_string()))?;
    let mut timeline = Timeline {
        notices: script.notices,
        ..Timeline::default()
    };
    // Each command makes at most four keys; blinks are bounded by the script's length.
    if script.commands.len() > MAX_TIMELINE_KEYS / 4 {
        return Err(SourceError::Input(format!(
            "{}: {} commands make over {MAX_TIMELINE_KEYS} keyframes (limits::MAX_TIMELINE_KEYS)",
            path.display(),
            script.commands.len()
        )));
    }
    let mut resolve = TargetNames::new(context);
    let mut blink_period = None;
    for (line, command) in &script.commands {
        let at = format!("{}:{line}", path.display());
        match command {
            AnimCommand::Expression {
                alias,
                begin,
                end,
                intensity,
            }
            | AnimCommand::Eyes {
                alias,
                begin,
                end,
                intensity,
                ..
            } => {
                let Some(target) = resolve.name(alias, &at) else {
                    continue;
                };
                let (b, e) = (begin / 1000.0, end / 1000.0);
                let d = ((e - b) / 4.0 + 0.001).min(0.4);
                let mut channel = Channel::new(&format!("{alias} (line {line})"));
                channel
                    .key(b, Shape::rest())
                    .key(b + d / 2.0, Shape::target(&target, *intensity))
                    .key(e - d, Shape::target(&target, *intensity))
                    .key(e - d / 2.0, Shape::rest());
                timeline.channels.push(channel);
            }
            AnimCommand::Viseme {
                file,
                end,
                language,
            } => {
                let file = find_file(file).map_err(|e| SourceError::Input(format!("{at}: {e}")))?;
                let file = read_phoneme_file(&file, FormatChoice::DetectedOrXface)?;
                timeline.notices.extend(file.notices);
                let lips = lipsync(
                    &file.timeline,
                    file.format,
                    language,
                    context,
                    options,
                    &mut timeline.notices,
                )?;
                timeline.length = timeline.length.max(end / 1000.0);
                timeline.speech.push((0.0, lips));
            }
            AnimCommand::HeadPointing {
                begin,
                end,
                weight,
                x,
                y,
                z,
            } => {
                let (b, e) = (begin / 1000.0, end / 1000.0);
                let quarter = (e - b) / 4.0;
                let au = |degrees: f32| fap_of_radians(f64::from(degrees * weight).to_radians());
                let faps = [(48, *z), (49, *x), (50, *y)]
                    .into_iter()
                    .filter_map(|(n, deg)| FapId::new(n).map(|f| (f, au(deg))))
                    .collect();
                let pose = Shape::faps(faps);
                let mut channel = Channel::new(&format!("Head (line {line})"));
                channel
                    .key(b, Shape::rest())
                    .key(b + quarter, pose.clone())
                    .key(e - quarter, pose)
                    .key(e, Shape::rest());
                timeline.channels.push(channel);
            }
            AnimCommand::BlinkEyes { period } => blink_period = Some((*period / 1000.0, at)),
        }
    }
    if let Some((period, at)) = blink_period
        && let Some(blink) = resolve.name("blink", &at)
    {
        let mut channel = Channel::new("BlinkEyes");
        let mut c = BLINK_FIRST;
        let end = timeline.duration();
        // Whole blinks within the script's length (Xface starts one whenever c < length and
        // lets it run past the end).
        while c + BLINK_CLOSE + BLINK_OPEN <= end {
            channel
                .key(c, Shape::rest())
                .key(c + BLINK_CLOSE, Shape::target(&blink, 1.0))
                .key(c + BLINK_CLOSE + BLINK_OPEN, Shape::rest());
            c += BLINK_CLOSE + BLINK_OPEN + 0.05 + period.max(0.05);
        }
        timeline.channels.push(channel);
    }
    timeline.notices.extend(resolve.notices);
    Ok(timeline)
}

/// Morph target names as scripts write them: exact, else ignoring case; unknown ones are
/// reported once and play nothing.
struct TargetNames<'a> {
    targets: &'a [String],
    reported: BTreeSet<String>,
    notices: Vec<String>,
}

impl<'a> TargetNames<'a> {
    fn new(context: &'a SourceContext) -> TargetNames<'a> {
        TargetNames {
            targets: &context.morph_targets,
            reported: BTreeSet::new(),
            notices: Vec::new(),
        }
    }

    fn name(&mut self, alias: &str, at: &str) -> Option<String> {
        let found = self
            .targets
            .iter()
            .find(|t| *t == alias)
            .or_else(|| self.targets.iter().find(|t| t.eq_ignore_ascii_case(alias)));
        if found.is_none() && self.reported.insert(alias.to_owned()) {
            self.notices.push(format!(
                "{at}: the face has no morph target `{alias}`; it plays nothing"
            ));
        }
        found.cloned()
    }
}

/// Params of the `anim` source.
#[derive(Deserialize, Default, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
struct AnimParams {
    file: String,
}

/// The `anim` source: an Xface `.anim` script.
pub(crate) struct AnimSourceFactory;

impl SourceFactory for AnimSourceFactory {
    fn info(&self) -> PluginInfo {
        PluginInfo::new(
            "anim",
            env!("CARGO_PKG_VERSION"),
            "an Xface .anim script (expressions, eyes, visemes from .pho, head pointing, blinks) in the keyframe blender",
        )
        .param("file", "\"\"", "the .anim script")
    }

    fn create(
        &self,
        params: Option<&str>,
        context: &SourceContext,
    ) -> Result<Box<dyn AnimationSource>, SourceError> {
        let p: AnimParams = parse_params(params)?;
        if p.file.is_empty() {
            return Err(SourceError::param("file", "name an .anim script"));
        }
        let timeline = anim_timeline(Path::new(&p.file), context, LipSyncOptions::default())?;
        Ok(Box::new(timeline))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_listed_param_defaults_are_the_defaults_animparams() {
        let info = AnimSourceFactory.info();
        assert_eq!(
            xface_plugin_api::testing::check_param_defaults::<AnimParams>(&info),
            Ok(())
        );
    }

    #[test]
    fn the_listed_param_defaults_are_the_defaults_phonemeparams() {
        let info = PhonemeSourceFactory.info();
        assert_eq!(
            xface_plugin_api::testing::check_param_defaults::<PhonemeParams>(&info),
            Ok(())
        );
    }
}
