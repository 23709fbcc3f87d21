//! `outcomes.parquet` (feature `parquet`): written beside outcomes.csv by `sweep` and
//! `sweep merge`, read back with the parquet crate's own reader, every value equal to the
//! CSV's (empty cell = null, numbers the same f64, text the same), and the same bytes
//! whatever the worker count or the sharding. (.ci/run also reads it with pyarrow:
//! tools/check_parquet.py.)

use crate::support::hoopsim;
use hoopsim::sweep::table::{TableColumn, Values};
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::record::Field;
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hoopsim-pq-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Rows of a Parquet file as the reader's fields, with the column names.
fn read_parquet(path: &Path) -> (Vec<String>, Vec<Vec<Field>>) {
    let reader = SerializedFileReader::new(std::fs::File::open(path).unwrap()).unwrap();
    let names = reader
        .metadata()
        .file_metadata()
        .schema_descr()
        .columns()
        .iter()
        .map(|c| c.name().to_string())
        .collect();
    let rows = reader
        .get_row_iter(None)
        .unwrap()
        .map(|r| {
            r.unwrap()
                .get_column_iter()
                .map(|(_, f)| f.clone())
                .collect()
        })
        .collect();
    (names, rows)
}

/// RFC 4180 CSV (quoted fields with doubled quotes; no line breaks inside fields here).
fn read_csv(path: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .map(|line| {
            let (mut fields, mut cur, mut quoted) = (Vec::new(), String::new(), false);
            let mut chars = line.chars().peekable();
            while let Some(c) = chars.next() {
                match (c, quoted) {
                    ('"', true) if chars.peek() == Some(&'"') => {
                        cur.push('"');
                        chars.next();
                    }
                    ('"', _) => quoted = !quoted,
                    (',', false) => fields.push(std::mem::take(&mut cur)),
                    _ => cur.push(c),
                }
            }
            fields.push(cur);
            fields
        })
        .collect()
}

/// A CSV cell and a Parquet field hold the same value.
fn same(cell: &str, f: &Field) -> bool {
    match f {
        Field::Null => cell.is_empty(),
        Field::Long(i) => cell == i.to_string(),
        Field::Double(x) => cell
            .parse::<f64>()
            .is_ok_and(|c| c == *x || (c.is_nan() && x.is_nan())),
        Field::Str(s) => cell == s,
        _ => false,
    }
}

/// Checks `dir`'s outcomes.parquet against its outcomes.csv; returns (numbers, nulls).
fn parquet_equals_csv(dir: &Path) -> (usize, usize) {
    let csv = read_csv(&dir.join("outcomes.csv"));
    let (names, rows) = read_parquet(&dir.join("outcomes.parquet"));
    assert_eq!(names, csv[0], "columns");
    assert_eq!(rows.len(), csv.len() - 1, "rows");
    let (mut numbers, mut nulls) = (0, 0);
    for (i, (row, cells)) in rows.iter().zip(&csv[1..]).enumerate() {
        assert_eq!(row.len(), cells.len(), "row {i}");
        for (j, (f, c)) in row.iter().zip(cells).enumerate() {
            assert!(
                same(c, f),
                "row {i} column {}: CSV {c:?}, Parquet {f:?}",
                names[j]
            );
            numbers += matches!(f, Field::Double(_)) as usize;
            nulls += matches!(f, Field::Null) as usize;
        }
    }
    (numbers, nulls)
}

#[test]
fn a_table_reads_back_with_nulls_numbers_and_text() {
    let text = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let table = vec![
        TableColumn {
            name: "variant".into(),
            values: Values::Int(vec![0, 1, 2]),
        },
        TableColumn {
            name: "drive.motor.force".into(),
            values: Values::Given(text(&["2", "", "3.5"])),
        },
        TableColumn {
            name: "drive.friction_scatter".into(),
            values: Values::Given(text(&["[1.0, 2.0]", "", "[3.0]"])),
        },
        TableColumn {
            name: "deployment_time_s".into(),
            values: Values::Float(vec![Some(5.25), None, Some(f64::NAN)]),
        },
        TableColumn {
            name: "error".into(),
            values: Values::Text(text(&["", "bad, \"key\"", ""])),
        },
    ];
    let dir = tmp("unit");
    let path = dir.join("t.parquet");
    hoopsim::sweep::parquet::write(&table, &path).unwrap();
    let (names, rows) = read_parquet(&path);
    assert_eq!(
        names,
        [
            "variant",
            "drive.motor.force",
            "drive.friction_scatter",
            "deployment_time_s",
            "error"
        ]
    );
    assert_eq!(rows.len(), 3);
    // A given number is a DOUBLE column, a list stays the text given, "" is a null.
    assert_eq!(rows[0][..2], [Field::Long(0), Field::Double(2.0)]);
    assert_eq!(rows[1][1], Field::Null);
    assert_eq!(rows[2][1], Field::Double(3.5));
    assert_eq!(rows[0][2], Field::Str("[1.0, 2.0]".into()));
    assert_eq!(rows[1][2], Field::Null);
    assert_eq!(rows[0][3], Field::Double(5.25));
    assert_eq!(rows[1][3], Field::Null);
    assert!(matches!(rows[2][3], Field::Double(x) if x.is_nan()));
    assert_eq!(rows[0][4], Field::Null);
    assert_eq!(rows[1][4], Field::Str("bad, \"key\"".into()));
    assert!(!dir.join("t.parquet.tmp").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sweep_writes_parquet_equal_to_its_csv_whatever_the_workers_and_shards() {
    // tests/sweep/parquet_small.toml: the taut string for 0.01 s, 8 variants (2 invalid),
    // numeric, text and list-valued swept keys; the outcomes a net-only run lacks
    // (deployment, surface) and the invalid rows are nulls.
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/sweep/parquet_small.toml");
    let f = file.to_str().unwrap();
    let dir = tmp("sweep");
    let one = dir.join("one");
    let two = dir.join("two");
    for (w, d) in [("1", &one), ("2", &two)] {
        let r = hoopsim([
            "sweep",
            f,
            "--workers",
            w,
            "--no-figures",
            "--out",
            d.to_str().unwrap(),
        ])
        .ok();
        assert!(r.stdout.contains("outcomes.parquet"), "{}", r.describe());
    }
    let bytes = |d: &Path| std::fs::read(d.join("outcomes.parquet")).unwrap();
    assert_eq!(
        bytes(&one),
        bytes(&two),
        "the Parquet file depends on the worker count"
    );
    let (numbers, nulls) = parquet_equals_csv(&one);
    // 4 rows ran (each at least sim time, energy residual, the group's peak and final mean
    // tension: 16 numbers) and 4 are invalid (each >= 20 empty outcome cells: 80 nulls).
    assert!(
        numbers >= 16 && nulls >= 80,
        "{numbers} numbers, {nulls} nulls"
    );
    let (_, rows) = read_parquet(&one.join("outcomes.parquet"));
    assert_eq!(rows.len(), 8);
    // Variants 0-3 have pretension -5 N: invalid, the swept number still a DOUBLE.
    assert_eq!(rows[0][2], Field::Double(-5.0));
    assert_eq!(rows[0][3], Field::Str("\"engineering\"".into()));
    assert!(
        matches!(&rows[0][5], Field::Str(s) if s.starts_with('[')),
        "{:?}",
        rows[0]
    );
    // Shards merged: the same bytes.
    let (s0, s1, merged) = (dir.join("s0"), dir.join("s1"), dir.join("merged"));
    for (s, d) in [("0/2", &s0), ("1/2", &s1)] {
        hoopsim([
            "sweep",
            f,
            "--shard",
            s,
            "--workers",
            "1",
            "--out",
            d.to_str().unwrap(),
        ])
        .ok();
    }
    let m = [s0.to_str().unwrap(), s1.to_str().unwrap()];
    hoopsim([
        "sweep",
        "merge",
        f,
        m[0],
        m[1],
        "--no-figures",
        "--out",
        merged.to_str().unwrap(),
    ])
    .ok();
    assert_eq!(bytes(&merged), bytes(&one));
    let _ = std::fs::remove_dir_all(&dir);
}
