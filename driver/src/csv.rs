//! Reading the CSV logs of a run folder (`diagnostics.csv`, a model's own logs).

use std::path::Path;

use crate::error::CliResult;

/// A CSV table: header and rows of numbers (empty or unreadable cells are NaN; rows of the
/// wrong length are skipped).
pub struct Csv {
    pub header: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl Csv {
    pub fn read(path: &Path) -> CliResult<Self> {
        let text = crate::input::read_text_bounded(path, "CSV log", crate::input::MAX_CSV_BYTES)?;
        Ok(Self::parse(&text))
    }
    fn parse(text: &str) -> Self {
        let mut lines = text.lines();
        let header: Vec<String> =
            lines.next().unwrap_or("").split(',').map(|h| h.trim().to_string()).collect();
        let rows = lines
            .filter(|l| !l.trim().is_empty())
            .map(|l| l.split(',').map(|c| c.trim().parse::<f64>().unwrap_or(f64::NAN)).collect::<Vec<_>>())
            .filter(|r| r.len() == header.len())
            .collect();
        Self { header, rows }
    }
    pub fn col(&self, name: &str) -> Option<Vec<f64>> {
        let k = self.header.iter().position(|h| h == name)?;
        Some(self.rows.iter().map(|r| r[k]).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_skips_ragged_rows_and_reads_bad_cells_as_nan() {
        let t = Csv::parse("step,t,energy\n0,0,1.5\n1,0.1\n2,0.2,x\n\n");
        assert_eq!(t.col("t").unwrap(), [0.0, 0.2]);
        assert!(t.col("energy").unwrap()[1].is_nan());
        assert!(t.col("nope").is_none());
        let e = Csv::parse("");
        assert_eq!(e.rows.len(), 0);
    }
}
