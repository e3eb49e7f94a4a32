//! The house as ARCHITECTURE.md draws it: each room of the host imports only rooms on floors
//! below its own, every module path and folder the document names exists, and the public API
//! does not grow.
//!
//! The ground floor is a crate of its own (`xface-core`): there the crate boundary is the check
//! (it cannot name the host). Above it, the floors are `FLOORS` and this test reads the imports.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use xface_tests::workspace;

/// The host's rooms (its top-level modules, with the crates it re-exports) from the ground up.
/// A room may import rooms of a lower floor only; rooms on one floor do not import each other.
const FLOORS: &[&[&str]] = &[
    &[
        "plugin_api",
        "mpeg4",
        "formats",
        "mesh",
        "diag",
        "limits",
        "files",
        "located_ron",
    ],
    &["plugins"],
    &["builtin"],
    &["config"],
    &["face", "placement"],
    &["animation"],
    &["play"],
    &["render", "fit"],
    &["gltf", "edit"],
    &["compare", "net"],
    &["sweep", "demo", "prelude"],
];

/// The most `pub` items the host's library and `xface-core` may have together. It comes down
/// when items become private and goes up only with a new room's API, said in its commit:
/// 900 → 957 for `fit` (FAP fitting), `compare::truth`, `animation::retarget` and
/// `limits::MAX_TRUTH_TARGETS`; 956 → 859 when every item was made `pub(crate)` and only
/// those were made `pub` again that something outside the crate (the binary, an example, a
/// bench, a plugin, the Python package, a test) needs, that a build with one feature alone
/// would otherwise find dead, or that public documentation names; 859 → 867 for the frame
/// step every loop runs (`play::playback::play_state`, `Step`) and a playback walked by a
/// program (`Frames::all`, `of`, `next`, `remaining`, `Playback::frame`,
/// `Timing::frame_count`); 868 for `LipSync::new` (a timeline turned into viseme weights had
/// no way in); 869 for `net::client::Connection::send` (a client read notifications but could
/// not send a task of its own); 877 for `animation::track`, FAPs from video (`TrackOptions`,
/// `TrackError`, `open_video`, `track_video`, `Tracked` and its `speed`, `tracker_module`).
const PUB_ITEMS_CEILING: usize = 877;

fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    let mut pending = vec![dir.to_path_buf()];
    while let Some(dir) = pending.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                pending.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                files.push(path);
            }
        }
    }
    files.sort();
    files
}

fn floor_of(room: &str) -> Option<usize> {
    FLOORS.iter().position(|floor| floor.contains(&room))
}

/// The code of a file without its comment lines (doc links name rooms without importing).
fn code_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim_start().starts_with("//"))
        .map(|(i, l)| (i + 1, l))
}

/// The rooms a line names as `crate::ROOM`.
fn rooms_named(line: &str) -> Vec<&str> {
    line.match_indices("crate::")
        .filter(|(at, _)| {
            // `xface_crate::` or `$crate::` are not this crate's paths.
            !line[..*at].ends_with(|c: char| c.is_alphanumeric() || c == '_' || c == '$')
        })
        .map(|(at, _)| {
            let rest = &line[at + "crate::".len()..];
            let end = rest
                .find(|c: char| !(c.is_alphanumeric() || c == '_'))
                .unwrap_or(rest.len());
            &rest[..end]
        })
        .collect()
}

#[test]
fn no_room_of_the_host_imports_a_floor_above_its_own() {
    let src = workspace().join("xface-host/src");
    let mut upward = Vec::new();
    for file in rust_files(&src) {
        let relative = file
            .strip_prefix(&src)
            .unwrap()
            .to_string_lossy()
            .into_owned();
        // The binary's argument parsing and printing stand on everything.
        if relative.starts_with("cli/") || relative == "main.rs" || relative == "lib.rs" {
            continue;
        }
        let room = relative
            .split('/')
            .next()
            .unwrap()
            .trim_end_matches(".rs")
            .to_owned();
        let own = floor_of(&room)
            .unwrap_or_else(|| panic!("room `{room}` ({relative}) is on no floor of FLOORS"));
        let text = std::fs::read_to_string(&file).unwrap();
        for (line_number, line) in code_lines(&text) {
            assert!(
                !line.contains("crate::{"),
                "{relative}:{line_number}: write one path per `use` (`crate::ROOM::…`), so the floors can be read"
            );
            for named in rooms_named(line) {
                let Some(floor) = floor_of(named) else {
                    panic!("{relative}:{line_number}: `crate::{named}` is on no floor of FLOORS");
                };
                if named != room && floor >= own {
                    upward.push(format!(
                        "{relative}:{line_number}: `{room}` (floor {own}) imports `{named}` (floor {floor})"
                    ));
                }
            }
        }
    }
    assert!(upward.is_empty(), "{}", upward.join("\n"));
}

#[test]
fn every_floor_names_rooms_that_exist() {
    let host = workspace().join("xface-host/src");
    let core = workspace().join("xface-core/src");
    for room in FLOORS.iter().flat_map(|f| f.iter()) {
        if *room == "plugin_api" {
            continue;
        }
        let found = [&host, &core]
            .iter()
            .any(|src| module_file(src, room).is_some());
        assert!(found, "FLOORS names `{room}`, which is no module");
    }
}

/// The file of module `name` in `dir` (`name.rs` or `name/mod.rs`).
fn module_file(dir: &Path, name: &str) -> Option<PathBuf> {
    [
        dir.join(format!("{name}.rs")),
        dir.join(name).join("mod.rs"),
    ]
    .into_iter()
    .find(|p| p.is_file())
}

/// Whether `path` (`room::module::item`, as ARCHITECTURE.md writes it) is a module of the
/// host or of `xface-core`, or an item in one: every segment a module, but the last, which
/// may be a name in the module it is in.
fn resolves(path: &str) -> Result<(), String> {
    let segments: Vec<&str> = path.split("::").collect();
    let host = workspace().join("xface-host/src");
    let core = workspace().join("xface-core/src");
    let root = if module_file(&host, segments[0]).is_some() {
        host
    } else {
        core
    };
    let mut dir = root;
    let mut file = None;
    for (i, segment) in segments.iter().enumerate() {
        match module_file(&dir, segment) {
            Some(found) => {
                dir = found.with_extension("");
                if found.ends_with("mod.rs") {
                    dir = found.parent().unwrap().to_path_buf();
                }
                file = Some(found);
            }
            None if i + 1 == segments.len() && file.is_some() => {
                let module = file.unwrap();
                let mut texts = vec![std::fs::read_to_string(&module).unwrap()];
                if module.ends_with("mod.rs") {
                    texts.extend(
                        rust_files(module.parent().unwrap())
                            .iter()
                            .map(|f| std::fs::read_to_string(f).unwrap()),
                    );
                }
                let is_word = |t: &str| {
                    t.match_indices(segment).any(|(at, _)| {
                        let before = t[..at].chars().next_back();
                        let after = t[at + segment.len()..].chars().next();
                        let boundary =
                            |c: Option<char>| c.is_none_or(|c| !(c.is_alphanumeric() || c == '_'));
                        boundary(before) && boundary(after)
                    })
                };
                return if texts.iter().any(|t| is_word(t)) {
                    Ok(())
                } else {
                    Err(format!("`{segment}` is not in {}", module.display()))
                };
            }
            None => return Err(format!("`{segment}` is no module")),
        }
    }
    Ok(())
}

#[test]
fn every_room_and_folder_architecture_names_exists() {
    let text = std::fs::read_to_string(workspace().join("ARCHITECTURE.md")).unwrap();
    let rooms: BTreeSet<&str> = FLOORS
        .iter()
        .flat_map(|f| f.iter().copied())
        .filter(|r| *r != "plugin_api")
        .collect();
    let mut missing = Vec::new();
    let mut checked = 0;
    for token in text.split('`').skip(1).step_by(2) {
        let token = token.trim_end_matches("()");
        let first = token.split("::").next().unwrap_or("");
        if token.contains("::") && rooms.contains(first) && !token.contains([' ', '{', '<']) {
            checked += 1;
            if let Err(why) = resolves(token) {
                missing.push(format!("`{token}`: {why}"));
            }
        } else if !token.contains(' ')
            && [
                "xface-host/",
                "xface-core/",
                "plugins/",
                "deformers/",
                "tests/",
                "docs/",
                "python/",
            ]
            .iter()
            .any(|top| token.starts_with(top))
        {
            checked += 1;
            let path = token.trim_end_matches("/*").trim_end_matches('/');
            if !workspace().join(path).exists() {
                missing.push(format!("`{token}`: no such file or folder"));
            }
        }
    }
    // Rooms named alone, as the code map's headings and bullets write them.
    for line in text.lines() {
        let named = line
            .strip_prefix("### `")
            .or_else(|| line.strip_prefix("- `"))
            .and_then(|rest| rest.split('`').next());
        if let Some(name) = named.filter(|n| n.chars().all(|c| c.is_ascii_lowercase() || c == '_'))
        {
            checked += 1;
            // The library as a whole and the binary's room, beside the floors.
            if !rooms.contains(name) && !["xface_host", "cli"].contains(&name) {
                missing.push(format!(
                    "`{name}`: a room on no floor of this test's FLOORS"
                ));
            }
        }
    }
    assert!(
        checked > 60,
        "only {checked} names checked: the parsing broke"
    );
    assert!(
        missing.is_empty(),
        "ARCHITECTURE.md names what is not there:\n{}",
        missing.join("\n")
    );
}

/// `pub` items (not fields) of a crate's sources, outside its binary's `cli/` and the prelude
/// (which names items of the rooms again and adds none).
fn pub_items(src: &Path) -> usize {
    let starts = [
        "fn ",
        "struct ",
        "enum ",
        "trait ",
        "const ",
        "static ",
        "type ",
        "mod ",
        "use ",
        "unsafe fn ",
        "async fn ",
    ];
    rust_files(src)
        .iter()
        .filter(|f| {
            let relative = f.strip_prefix(src).unwrap();
            !relative.starts_with("cli")
                && !relative.ends_with("main.rs")
                && !relative.ends_with("prelude.rs")
        })
        .map(|f| {
            let text = std::fs::read_to_string(f).unwrap();
            code_lines(&text)
                .filter(|(_, l)| {
                    l.trim_start()
                        .strip_prefix("pub ")
                        .is_some_and(|rest| starts.iter().any(|s| rest.starts_with(s)))
                })
                .count()
        })
        .sum()
}

#[test]
fn the_public_api_does_not_grow() {
    let host = pub_items(&workspace().join("xface-host/src"));
    let core = pub_items(&workspace().join("xface-core/src"));
    eprintln!(
        "pub items: {host} in xface-host, {core} in xface-core, {} in all",
        host + core
    );
    assert!(
        host + core <= PUB_ITEMS_CEILING,
        "{} pub items ({host} in xface-host, {core} in xface-core), over the ceiling of {PUB_ITEMS_CEILING}: make what only the crate uses pub(crate)",
        host + core
    );
}
