//! The sensor files of `jnd lux`: CSV in, the same CSV with readings out.
//!
//! Columns are found by name (`x,y,z,nx,ny,nz`, in any order and case), so a file exported
//! from a spreadsheet or a lighting program's grid can keep its own columns (a sensor's
//! name, its room): every other column is passed through to the output unchanged. Lines
//! starting with `#` are comments; blank lines are skipped. The output appends
//! `lux,direct_lux,indirect_lux,lux_error`; columns of those names already in the input (a
//! previous run's output fed back in) are replaced.

use std::io::Read;

use anyhow::{Context as _, anyhow};
use glam::Vec3;
use jnd_lighting::{Sensor, SensorEstimate};

/// The columns every sensor file has: position (m) and the sensing surface's normal.
pub const SENSOR_COLUMNS: [&str; 6] = ["x", "y", "z", "nx", "ny", "nz"];

/// The columns a run writes.
const READING_COLUMNS: [&str; 4] = ["lux", "direct_lux", "indirect_lux", "lux_error"];

/// A parsed sensor file: the sensors and the columns to pass through.
#[derive(Debug)]
pub struct SensorTable {
    /// One per data row.
    pub sensors: Vec<Sensor>,
    /// Names of the passed-through columns (every input column but the readings').
    kept_header: Vec<String>,
    /// Each row's passed-through fields.
    kept_rows: Vec<Vec<String>>,
}

impl SensorTable {
    /// The table of a calculation grid's points: their row and column, position and normal.
    pub fn of_grid(grid: &jnd_lighting::Grid) -> Self {
        let kept_header = ["grid_row", "grid_column"].into_iter().chain(SENSOR_COLUMNS).map(String::from).collect();
        let kept_rows = grid
            .sensors
            .iter()
            .zip(&grid.cells)
            .map(|(s, &(r, c))| {
                let (p, n) = (s.position, s.normal);
                let mut row = vec![r.to_string(), c.to_string()];
                row.extend([p.x, p.y, p.z, n.x, n.y, n.z].map(|v| format!("{v:.4}")));
                row
            })
            .collect();
        Self { sensors: grid.sensors.clone(), kept_header, kept_rows }
    }

    /// Reads a sensor file. Errors name the line and the column.
    pub fn read(input: impl Read) -> anyhow::Result<Self> {
        let mut reader = csv::ReaderBuilder::new().comment(Some(b'#')).trim(csv::Trim::All).from_reader(input);
        let header: Vec<String> =
            reader.headers().context("cannot read the header line")?.iter().map(String::from).collect();
        let index = |name: &str| -> anyhow::Result<usize> {
            let mut found = header.iter().enumerate().filter(|(_, h)| h.eq_ignore_ascii_case(name));
            match (found.next(), found.next()) {
                (Some((i, _)), None) => Ok(i),
                (None, _) => Err(anyhow!(
                    "the header has no `{name}` column (a sensor file needs {}; found `{}`)",
                    SENSOR_COLUMNS.join(","),
                    header.join(",")
                )),
                (Some(_), Some(_)) => Err(anyhow!("the header names the `{name}` column twice")),
            }
        };
        let columns = SENSOR_COLUMNS.map(index);
        let columns: Vec<usize> = columns.into_iter().collect::<anyhow::Result<_>>()?;
        let kept: Vec<usize> =
            (0..header.len()).filter(|i| !READING_COLUMNS.iter().any(|r| header[*i].eq_ignore_ascii_case(r))).collect();
        let mut table = SensorTable {
            sensors: Vec::new(),
            kept_header: kept.iter().map(|&i| header[i].clone()).collect(),
            kept_rows: Vec::new(),
        };
        for record in reader.records() {
            let record = record.map_err(|e| match e.position() {
                Some(p) => anyhow!("line {}: {}", p.line(), describe(&e)),
                None => anyhow!("{}", describe(&e)),
            })?;
            let line = record.position().map_or(0, csv::Position::line);
            let mut v = [0.0f32; 6];
            for ((slot, &column), name) in v.iter_mut().zip(&columns).zip(SENSOR_COLUMNS) {
                let field = &record[column];
                *slot = field
                    .parse::<f32>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| anyhow!("line {line}: {name} = `{field}` is not a finite number"))?;
            }
            let Some(normal) = Vec3::new(v[3], v[4], v[5]).try_normalize() else {
                return Err(anyhow!("line {line}: the normal (nx, ny, nz) has zero length"));
            };
            table.sensors.push(Sensor { position: Vec3::new(v[0], v[1], v[2]), normal });
            table.kept_rows.push(kept.iter().map(|&i| record[i].to_string()).collect());
        }
        Ok(table)
    }

    /// The output file: the passed-through columns, each sensor's reading and its 95 %
    /// error (`lux_error`, lux).
    pub fn write_estimates(&self, estimates: &[SensorEstimate]) -> Vec<u8> {
        let header = self.kept_header.iter().map(String::as_str).chain(READING_COLUMNS);
        let mut rows = vec![header.map(String::from).collect::<Vec<_>>()];
        for (kept, e) in self.kept_rows.iter().zip(estimates) {
            let mut row = kept.clone();
            let r = e.reading;
            row.extend(
                [r.lux(), jnd_image::luminance(r.direct), jnd_image::luminance(r.indirect), e.lux_error]
                    .map(|x| format!("{x:.6}")),
            );
            rows.push(row);
        }
        let mut out = Vec::new();
        for row in rows {
            // A row starting with `#` would read back as a comment: such a row is quoted.
            let style = if row.first().is_some_and(|f| f.starts_with('#')) {
                csv::QuoteStyle::Always
            } else {
                csv::QuoteStyle::Necessary
            };
            let mut writer = csv::WriterBuilder::new().quote_style(style).from_writer(&mut out);
            writer.write_record(&row).expect("writing CSV into memory cannot fail");
            writer.flush().expect("flushing CSV into memory cannot fail");
        }
        out
    }
}

/// A CSV error in words, without the crate's position prefix (the caller names the line).
fn describe(e: &csv::Error) -> String {
    match e.kind() {
        csv::ErrorKind::UnequalLengths { expected_len, len, .. } => {
            format!("expected {expected_len} fields as in the header, found {len}")
        }
        csv::ErrorKind::Utf8 { .. } => "not valid UTF-8".into(),
        _ => e.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use jnd_lighting::Reading;

    fn read(text: &str) -> anyhow::Result<SensorTable> {
        SensorTable::read(text.as_bytes())
    }

    #[test]
    fn columns_are_found_by_name_and_others_pass_through() {
        let table =
            read("# a grid on the desk\nname, NZ, x,y,z,nx,ny,room\n\ndesk 1, 1, 1,2,3,0,0,A\n# end\n").unwrap();
        assert_eq!(table.sensors, vec![Sensor { position: Vec3::new(1.0, 2.0, 3.0), normal: Vec3::Z }]);
        let reading = SensorEstimate { reading: Reading { direct: [300.0; 3], indirect: [50.0; 3] }, lux_error: 1.5 };
        let out = String::from_utf8(table.write_estimates(&[reading])).unwrap();
        assert_eq!(
            out,
            "name,NZ,x,y,z,nx,ny,room,lux,direct_lux,indirect_lux,lux_error\ndesk 1,1,1,2,3,0,0,A,350.000000,300.000000,50.000000,1.500000\n"
        );
        // A previous output read back in has its readings replaced, not doubled.
        let again = read(&out).unwrap();
        let twice = String::from_utf8(again.write_estimates(&[reading])).unwrap();
        assert_eq!(twice, out);
        // A sensor named like a comment stays a sensor.
        let hashed = read("name,x,y,z,nx,ny,nz\n\"#1\",0,0,0,0,1,0\n").unwrap();
        let written = hashed.write_estimates(&[reading]);
        assert_eq!(read(std::str::from_utf8(&written).unwrap()).unwrap().sensors.len(), 1);
    }

    #[test]
    fn a_bad_sensor_file_names_its_line_and_column() {
        let message = |text: &str| format!("{:#}", read(text).unwrap_err());
        assert!(message("x,y,z\n1,2,3\n").contains("no `nx` column"));
        assert!(message("x,y,z,nx,ny,nz,X\n").contains("`x` column twice"));
        assert!(message("x,y,z,nx,ny,nz\n0,0,0,0,1,0\n1,2,three,0,1,0\n").contains("line 3: z = `three`"));
        assert!(message("x,y,z,nx,ny,nz\n0,0,0,0,0,0\n").contains("line 2: the normal"));
        assert!(message("x,y,z,nx,ny,nz\n0,0,0,0,1\n").contains("line 2: expected 6 fields"));
        assert!(message("x,y,z,nx,ny,nz\n0,0,inf,0,1,0\n").contains("not a finite number"));
    }
}
