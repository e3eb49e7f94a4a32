//! SMIL-Agent scripts (reference §7), the subset XfaceClient's XSmilAgent read: `par` and
//! `seq` groups, `speech` (text with `<mark id>`s, or an existing WAV by `file`),
//! `speech-animation` (an affect over a speech or between its marks), `action` and
//! `emotion-display` (eyes turning, head pointing, `<parameter>`s), `switch` (its children are
//! walked, as Xface did); `system-language` and `channel` are inherited downward.
//! Other elements are skipped with a notice and their children walked.
//!
//! Times are SMIL clock values, read correctly: `5ms` is 5 milliseconds (Xface read 500),
//! `2s`, `1.5min`, `0.5h`, a bare number is seconds, `mm:ss(.f)` and `hh:mm:ss(.f)`.

use crate::diag::{Location, SyntaxError, quoted};
use crate::limits::MAX_SCRIPT_SECONDS;

/// `begin`, `end` and `dur` of an element, in seconds.
#[derive(Clone, Copy, PartialEq, Debug, Default)]
pub struct Timing {
    /// Offset from where the parent places the element.
    pub begin: Option<f64>,
    /// End, from the same origin as `begin`.
    pub end: Option<f64>,
    /// Length.
    pub dur: Option<f64>,
}

/// A piece of a speech: text to say, or a mark between the words.
#[derive(Clone, PartialEq, Debug)]
pub enum Piece {
    /// Words.
    Text(String),
    /// `<mark id="…"/>`.
    Mark(String),
}

/// An element of a script.
#[derive(Clone, PartialEq, Debug)]
pub enum Element {
    /// `par` (children together) or `seq` (one after another).
    Group {
        /// `seq` when true.
        sequential: bool,
        /// Its timing.
        timing: Timing,
        /// Its children in order.
        children: Vec<Element>,
    },
    /// `speech`.
    Speech {
        /// `id` (a WAV's stem when a `file` is given without one).
        id: String,
        /// The words and marks.
        pieces: Vec<Piece>,
        /// `file`: a recorded WAV instead of synthesis.
        file: Option<String>,
        /// The inherited `system-language`.
        language: String,
        /// Its timing.
        timing: Timing,
        /// Line of the element, for messages.
        line: usize,
    },
    /// `speech-animation`, `action` or `emotion-display`.
    Animation {
        /// What it shows.
        what: Animation,
        /// The inherited `channel` (e.g. `alice-face`, `alice-eyes`, `alice-head`).
        channel: String,
        /// `content-id`: the speech it spans.
        content: Option<String>,
        /// `content-begin`: the mark it starts at.
        content_begin: Option<String>,
        /// `content-end`: the mark it ends at.
        content_end: Option<String>,
        /// `intensity` (default 1).
        intensity: f32,
        /// Its timing.
        timing: Timing,
        /// Line of the element, for messages.
        line: usize,
    },
}

/// What an animation element shows.
#[derive(Clone, PartialEq, Debug)]
pub enum Animation {
    /// `speech-animation affect=…` or `emotion-display`: an expression (none when the affect
    /// is missing).
    Affect(Option<String>),
    /// `action action-type=… <parameter>…`.
    Action {
        /// `action-type`, e.g. `turning`, `pointing`.
        kind: String,
        /// The `<parameter>` texts.
        parameters: Vec<String>,
    },
}

/// A script read: its top element and the notices (skipped elements).
#[derive(Clone, PartialEq, Debug)]
pub struct SmilScript {
    /// The top element (a group, or a single speech/animation).
    pub root: Element,
    /// What was skipped.
    pub notices: Vec<String>,
}

/// Reads a script; `file` names it in messages.
pub fn read_smil(text: &str, file: &str) -> Result<SmilScript, SyntaxError> {
    let document = roxmltree::Document::parse(text).map_err(|e| {
        let pos = e.pos();
        SyntaxError::new(
            Location::new(file, pos.row as usize, pos.col as usize),
            "well-formed XML",
            e.to_string(),
        )
    })?;
    crate::diag::check_xml_depth(&document, file, text)?;
    let mut reader = Reader {
        file,
        text,
        notices: Vec::new(),
    };
    let inherited = Inherited {
        language: "english".into(),
        channel: String::new(),
    };
    let mut elements = reader.element(document.root_element(), &inherited)?;
    let root = if elements.len() == 1 {
        elements.remove(0)
    } else {
        Element::Group {
            sequential: false,
            timing: Timing::default(),
            children: elements,
        }
    };
    Ok(SmilScript {
        root,
        notices: reader.notices,
    })
}

/// What a SMIL clock value must be, said in errors.
const CLOCK: &str = "a time such as 2s, 500ms, 1.5min or 00:01.5";

/// Reads a SMIL clock value into seconds; the error says what was expected.
pub(crate) fn parse_clock(text: &str) -> Result<f64, String> {
    let t = text.trim();
    let bad = || CLOCK.to_owned();
    let number = |s: &str| {
        s.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite() && *v >= 0.0)
            .ok_or_else(bad)
    };
    let seconds = if t.contains(':') {
        let parts: Vec<&str> = t.split(':').collect();
        if parts.len() > 3 {
            return Err(bad());
        }
        parts.iter().try_fold(0.0, |total, part| {
            Ok::<f64, String>(total * 60.0 + number(part)?)
        })?
    } else {
        let units = [("ms", 0.001), ("min", 60.0), ("h", 3600.0), ("s", 1.0)];
        match units
            .iter()
            .find_map(|(unit, scale)| Some((t.strip_suffix(unit)?, scale)))
        {
            Some((value, scale)) => number(value)? * scale,
            None => number(t)?,
        }
    };
    if seconds > MAX_SCRIPT_SECONDS {
        return Err(format!(
            "a time of at most {MAX_SCRIPT_SECONDS} s (limits::MAX_SCRIPT_SECONDS)"
        ));
    }
    Ok(seconds)
}

struct Inherited {
    language: String,
    channel: String,
}

struct Reader<'a> {
    file: &'a str,
    text: &'a str,
    notices: Vec<String>,
}

impl Reader<'_> {
    fn line(&self, node: roxmltree::Node) -> usize {
        crate::diag::line_column(self.text, node.range().start).0
    }

    fn error(&self, node: roxmltree::Node, expected: &str, found: String) -> SyntaxError {
        SyntaxError::new(
            Location::of_offset(self.file, self.text, node.range().start),
            expected,
            found,
        )
    }

    fn time(&self, node: roxmltree::Node, attribute: &str) -> Result<Option<f64>, SyntaxError> {
        node.attribute(attribute)
            .map(|text| {
                parse_clock(text).map_err(|expected| {
                    self.error(node, &format!("in `{attribute}` {expected}"), quoted(text))
                })
            })
            .transpose()
    }

    fn timing(&self, node: roxmltree::Node) -> Result<Timing, SyntaxError> {
        Ok(Timing {
            begin: self.time(node, "begin")?,
            end: self.time(node, "end")?,
            dur: self.time(node, "dur")?,
        })
    }

    /// The elements a node stands for: itself, or its children when it is one to skip.
    fn element(
        &mut self,
        node: roxmltree::Node,
        inherited: &Inherited,
    ) -> Result<Vec<Element>, SyntaxError> {
        let here = Inherited {
            language: node
                .attribute("system-language")
                .map_or_else(|| inherited.language.clone(), str::to_owned),
            channel: node
                .attribute("channel")
                .map_or_else(|| inherited.channel.clone(), str::to_owned),
        };
        let name = node.tag_name().name();
        let element = match name {
            "par" | "seq" => Element::Group {
                sequential: name == "seq",
                timing: self.timing(node)?,
                children: self.children(node, &here)?,
            },
            "speech" => self.speech(node, &here)?,
            "speech-animation" | "emotion-display" => {
                self.animation(node, &here, Animation::Affect(attribute(node, "affect")))?
            }
            "action" => {
                let parameters = node
                    .children()
                    .filter(|c| c.has_tag_name("parameter"))
                    .map(|c| c.text().unwrap_or("").trim().to_owned())
                    .collect();
                let kind = attribute(node, "action-type").unwrap_or_default();
                self.animation(node, &here, Animation::Action { kind, parameters })?
            }
            "switch" => return self.children(node, &here),
            other => {
                self.notices.push(format!(
                    "{}:{}: <{other}> is not part of SMIL-Agent; its children are read",
                    self.file,
                    self.line(node)
                ));
                return self.children(node, &here);
            }
        };
        Ok(vec![element])
    }

    fn children(
        &mut self,
        node: roxmltree::Node,
        inherited: &Inherited,
    ) -> Result<Vec<Element>, SyntaxError> {
        let mut children = Vec::new();
        for child in node.children().filter(roxmltree::Node::is_element) {
            children.extend(self.element(child, inherited)?);
        }
        Ok(children)
    }

    fn speech(
        &mut self,
        node: roxmltree::Node,
        inherited: &Inherited,
    ) -> Result<Element, SyntaxError> {
        let mut pieces = Vec::new();
        for child in node.children() {
            if child.is_text() {
                let words = child
                    .text()
                    .unwrap_or("")
                    .split_whitespace()
                    .collect::<Vec<_>>()
                    .join(" ");
                if !words.is_empty() {
                    pieces.push(Piece::Text(words));
                }
            } else if child.has_tag_name("mark") {
                let id = attribute(child, "id").ok_or_else(|| {
                    self.error(child, "<mark id=\"…\"/>", "a mark without id".into())
                })?;
                pieces.push(Piece::Mark(id));
            }
        }
        let file = attribute(node, "file");
        let id = attribute(node, "id")
            .or_else(|| {
                file.as_deref().and_then(|f| {
                    std::path::Path::new(f)
                        .file_stem()
                        .map(|s| s.to_string_lossy().into_owned())
                })
            })
            .unwrap_or_default();
        if file.is_none() && !pieces.iter().any(|p| matches!(p, Piece::Text(_))) {
            return Err(self.error(
                node,
                "words to say or a file=\"….wav\"",
                "an empty <speech>".into(),
            ));
        }
        Ok(Element::Speech {
            id,
            pieces,
            file,
            language: inherited.language.clone(),
            timing: self.timing(node)?,
            line: self.line(node),
        })
    }

    fn animation(
        &mut self,
        node: roxmltree::Node,
        inherited: &Inherited,
        what: Animation,
    ) -> Result<Element, SyntaxError> {
        let intensity = match node.attribute("intensity") {
            None => 1.0,
            Some(text) => text
                .trim()
                .parse::<f32>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| self.error(node, "an intensity such as 0.5", quoted(text)))?,
        };
        Ok(Element::Animation {
            what,
            channel: inherited.channel.clone(),
            content: attribute(node, "content-id"),
            content_begin: attribute(node, "content-begin"),
            content_end: attribute(node, "content-end"),
            intensity,
            timing: self.timing(node)?,
            line: self.line(node),
        })
    }
}

fn attribute(node: roxmltree::Node, name: &str) -> Option<String> {
    node.attribute(name)
        .map(str::trim)
        .filter(|v| !v.is_empty())
        .map(str::to_owned)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clock_values_are_read_as_smil_defines_them() {
        let cases = [
            ("5ms", 0.005),
            ("50ms", 0.05),
            ("500ms", 0.5),
            ("2s", 2.0),
            ("1.5", 1.5),
            ("1.5min", 90.0),
            ("0.5h", 1800.0),
            ("01:02.5", 62.5),
            ("0:59:59", 3599.0),
        ];
        for (text, seconds) in cases {
            let got = parse_clock(text).unwrap();
            assert!((got - seconds).abs() < 1e-12, "{text}: {got}");
        }
        for bad in [
            "", "abc", "-1s", "5 ms x", "1:2:3:4", "NaNs", "1:00:01", "2h",
        ] {
            assert!(parse_clock(bad).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn speech_keeps_its_marks_between_the_words() {
        let script = read_smil(
            r#"<par system-language="english"><speech id="s"><mark id="*1*"/>Hello
            there, <mark id="*2*"/> friend.</speech></par>"#,
            "t.smil",
        )
        .unwrap();
        let Element::Group { children, .. } = script.root else {
            panic!("a group");
        };
        let Element::Speech {
            pieces, language, ..
        } = &children[0]
        else {
            panic!("a speech");
        };
        assert_eq!(language, "english");
        assert_eq!(
            pieces,
            &[
                Piece::Mark("*1*".into()),
                Piece::Text("Hello there,".into()),
                Piece::Mark("*2*".into()),
                Piece::Text("friend.".into()),
            ]
        );
    }

    #[test]
    fn errors_name_the_line_and_what_was_wrong() {
        let error =
            read_smil("<seq>\n  <action dur=\"2 parsecs\"/>\n</seq>", "bad.smil").unwrap_err();
        assert_eq!(error.location.line, 2);
        assert!(error.to_string().starts_with("bad.smil:2:"), "{error}");
        assert!(error.to_string().contains("2 parsecs"), "{error}");
        let error = read_smil("<par><speech id=\"x\"/></par>", "e.smil").unwrap_err();
        assert!(error.to_string().contains("an empty <speech>"), "{error}");
        assert!(read_smil("<par>", "x.smil").is_err());
    }
}
