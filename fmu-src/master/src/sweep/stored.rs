//! A finished row of sweep.csv as a sweep keeps it until the sweep ends: its cells in the
//! header's column order, one string and where each cell ends. A row as a map of column names
//! to cells ([`super::run::Row`]) took some 3 kB (3 GB for a resume of 1e6 rows); this takes
//! the cells' bytes and 4 bytes a column.

use super::run::Row;
use std::sync::Arc;

/// One row of sweep.csv, read-only but for [`Stored::set`].
#[derive(Debug, Clone)]
pub struct Stored {
    /// The columns, shared by every row of the sweep.
    head: Arc<[String]>,
    text: Box<str>,
    /// The end of each column's cell in `text` (a cell begins where the one before ends).
    ends: Box<[u32]>,
}

impl Stored {
    /// `row`'s cells in the columns of `head` (a column it has not: empty; a cell in a column
    /// `head` has not is not kept, as sweep.csv, written in `head`'s columns, would not have it).
    pub fn new(head: &Arc<[String]>, row: &Row) -> Stored {
        Stored::of_cells(head, head.iter().map(|h| row.get(h).map_or("", String::as_str)))
    }

    fn of_cells<'a>(head: &Arc<[String]>, cells: impl Iterator<Item = &'a str>) -> Stored {
        let mut text = String::new();
        let mut ends = Vec::with_capacity(head.len());
        for c in cells {
            text.push_str(c);
            // (a row is read from a file of at most 64 MB and 16 kB a case: far below 4 GB)
            ends.push(u32::try_from(text.len()).unwrap_or(u32::MAX));
        }
        Stored { head: Arc::clone(head), text: text.into_boxed_str(), ends: ends.into_boxed_slice() }
    }

    /// The cells in the header's order.
    pub fn cells(&self) -> impl Iterator<Item = &str> {
        (0..self.ends.len()).map(|i| self.cell(i))
    }

    fn cell(&self, i: usize) -> &str {
        let start = if i == 0 { 0 } else { self.ends.get(i - 1).map_or(0, |e| *e as usize) };
        let end = self.ends.get(i).map_or(start, |e| *e as usize);
        self.text.get(start..end).unwrap_or("")
    }

    /// The cell in `column`, None for a column the header has not.
    pub fn get(&self, column: &str) -> Option<&str> {
        self.head.iter().position(|h| h == column).map(|i| self.cell(i))
    }

    /// Sets the cell in `column` (a column the header has not: nothing).
    pub fn set(&mut self, column: &str, value: &str) {
        let Some(at) = self.head.iter().position(|h| h == column) else { return };
        if self.cell(at) == value {
            return;
        }
        let cells: Vec<String> = self.cells().enumerate().map(|(i, c)| if i == at { value.to_owned() } else { c.to_owned() }).collect();
        *self = Stored::of_cells(&self.head, cells.iter().map(String::as_str));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stored_row_gives_back_each_cell_by_its_column_and_keeps_only_the_header_columns() {
        let head: Arc<[String]> = ["run_id", "status", "error"].map(String::from).into();
        let row: Row = [("run_id", "ab"), ("error", "a, \"b\"\n"), ("other", "x")].into_iter().map(|(a, b)| (a.to_owned(), b.to_owned())).collect();
        let mut s = Stored::new(&head, &row);
        assert_eq!(s.cells().collect::<Vec<_>>(), ["ab", "", "a, \"b\"\n"]);
        assert_eq!((s.get("status"), s.get("other")), (Some(""), None));
        s.set("status", "ok");
        s.set("other", "y");
        assert_eq!(s.cells().collect::<Vec<_>>(), ["ab", "ok", "a, \"b\"\n"]);
    }
}
