//! The MPEG-4 tables against the FAP table of `docs/xface-reference.md` §10.

use xface_host::mpeg4::{FAP_TABLE, FapUnit};
use xface_tests::shared_file;

/// Every row: 0-based index, name, Xface unit, MPEG-4 unit, Xface direction, feature point.
#[test]
fn fap_table_matches_the_xface_reference() {
    let Some(path) = shared_file("docs/xface-reference.md") else {
        return;
    };
    let reference = std::fs::read_to_string(path).unwrap();
    let mut rows = 0;
    for line in reference.lines().filter(|l| l.starts_with("| ")) {
        let cols: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
        let Ok(number) = cols[0].parse::<usize>() else {
            continue;
        };
        let info = &FAP_TABLE[number - 1];
        assert_eq!(cols[1], (number - 1).to_string(), "FAP {number} index");
        // Xface calls FAP 2 "emotion"; the standard's name is "expression".
        let name = if number == 2 { "expression" } else { cols[2] };
        assert!(
            name.eq_ignore_ascii_case(info.name),
            "FAP {number}: {name} vs {}",
            info.name
        );
        let unit_name = |unit: Option<FapUnit>| unit.map_or("-", FapUnit::name);
        let xface_unit = cols[3].split_whitespace().next().unwrap();
        assert_eq!(
            xface_unit,
            unit_name(info.xface_unit),
            "FAP {number} Xface unit"
        );
        assert_eq!(cols[4], unit_name(info.unit), "FAP {number} MPEG-4 unit");
        let direction: Vec<f32> = cols[5]
            .trim_matches(|c| c == '(' || c == ')')
            .split(',')
            .map(|v| v.trim().parse().unwrap())
            .collect();
        assert_eq!(
            direction,
            info.xface_direction.to_vec(),
            "FAP {number} direction"
        );
        let point = info.feature_points.first().map(ToString::to_string);
        assert_eq!(
            cols[6],
            point.as_deref().unwrap_or("-"),
            "FAP {number} feature point"
        );
        rows += 1;
    }
    assert_eq!(rows, 68, "rows found in the reference table");
}
