//! CSV tables of rows that serialise, written by the `csv` crate: numbers in their shortest form
//! that reads back to the same bits, the header from the row type's field names.

use serde::Serialize;

/// A CSV table of `rows` whose header is the row type's field names, written even when there is
/// no row.
pub fn table<R: Serialize + Default>(rows: impl IntoIterator<Item = R>) -> Vec<u8> {
    let mut rows = rows.into_iter().peekable();
    if rows.peek().is_none() {
        let probe = table([R::default()]);
        let end = probe.iter().position(|&b| b == b'\n').map_or(0, |k| k + 1);
        return probe[..end].to_vec();
    }
    let mut out = csv::Writer::from_writer(Vec::new());
    for row in rows {
        out.serialize(row)
            .expect("a row of numbers and text serialises");
    }
    out.into_inner().expect("a table in memory is written")
}

/// A CSV table of `rows` under the header `cells` (for columns named at run time).
pub fn table_with_header<R: Serialize>(
    cells: &[&str],
    rows: impl IntoIterator<Item = R>,
) -> Vec<u8> {
    let mut out = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(Vec::new());
    out.write_record(cells)
        .expect("a table in memory is written");
    for row in rows {
        out.serialize(row)
            .expect("a row of numbers and text serialises");
    }
    out.into_inner().expect("a table in memory is written")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Serialize, Default)]
    struct Row {
        x_m: f64,
        count: usize,
    }

    #[test]
    fn a_table_has_its_header_with_and_without_rows() {
        let rows = [
            Row { x_m: 0.1, count: 3 },
            Row {
                x_m: 1e-12,
                count: 0,
            },
        ];
        assert_eq!(table(rows), b"x_m,count\n0.1,3\n1e-12,0\n");
        assert_eq!(table(Vec::<Row>::new()), b"x_m,count\n");
        assert_eq!(
            table_with_header(&["a", "b"], [(1.5, "w")]),
            b"a,b\n1.5,w\n"
        );
    }
}
