//! The experiment report as data (sections of text, tables and figures), written as one
//! self-contained HTML page (figures inline as SVG, no scripts, no network) and as Markdown
//! that links the figure files.

use crate::figure::{esc, Figure};
use seaway_core::io::write_atomic;
use std::fmt::Write;
use std::path::Path;

#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// Also the key of this table in `metrics.json`.
    pub id: String,
    pub caption: String,
    /// Heading of the first column, the row keys (`method` in the experiment's tables).
    pub row_heading: String,
    /// Column keys (`metrics.json` field names) and their headings.
    pub columns: Vec<(String, String)>,
    /// Row key (`metrics.json` method name) and the cells, one per column.
    pub rows: Vec<(String, Vec<String>)>,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Block {
    Text(String),
    Table(Table),
    /// A figure and the stem of its files (`figures/<stem>.svg`, `.png`).
    Figure(Figure, String),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Section {
    pub title: String,
    pub blocks: Vec<Block>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    pub title: String,
    pub sections: Vec<Section>,
}

const CSS: &str = "body{font-family:Helvetica,Arial,sans-serif;max-width:1000px;margin:2em auto;padding:0 1em;color:#222;line-height:1.45}\
table{border-collapse:collapse;margin:0.6em 0 1.4em}th,td{border:1px solid #bbb;padding:3px 8px;text-align:right}td{white-space:nowrap}\
th:first-child,td:first-child{text-align:left}thead th{background:#eef2f6}caption{caption-side:top;text-align:left;font-weight:bold;padding:4px 0}\
figure{margin:1em 0}figcaption{font-size:0.9em;color:#555}svg{max-width:100%;height:auto}code{background:#f3f3f3;padding:0 3px}";

impl Report {
    pub fn html(&self) -> String {
        let mut s = String::new();
        let _ = write!(
            s,
            "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title><style>{CSS}</style></head><body>\n<h1>{}</h1>\n",
            esc(&self.title),
            esc(&self.title)
        );
        for sec in &self.sections {
            let _ = writeln!(s, "<h2>{}</h2>", esc(&sec.title));
            for b in &sec.blocks {
                match b {
                    Block::Text(t) => {
                        let _ = writeln!(s, "<p>{}</p>", inline_code_html(t));
                    }
                    Block::Table(t) => {
                        let _ = write!(
                            s,
                            "<table id=\"{}\"><caption>{}</caption><thead><tr><th>{}</th>",
                            esc(&t.id),
                            esc(&t.caption),
                            esc(&t.row_heading)
                        );
                        for (_, h) in &t.columns {
                            let _ = write!(s, "<th>{}</th>", esc(h));
                        }
                        s.push_str("</tr></thead><tbody>");
                        for (key, cells) in &t.rows {
                            let _ =
                                write!(s, "<tr data-row=\"{}\"><td>{}</td>", esc(key), esc(key));
                            for ((col, _), c) in t.columns.iter().zip(cells) {
                                let _ = write!(s, "<td data-col=\"{}\">{}</td>", esc(col), esc(c));
                            }
                            s.push_str("</tr>");
                        }
                        s.push_str("</tbody></table>\n");
                    }
                    Block::Figure(f, stem) => {
                        let _ = writeln!(
                            s,
                            "<figure id=\"fig-{}\">{}<figcaption>{} (files: <code>figures/{stem}.svg</code>, <code>figures/{stem}.png</code>)</figcaption></figure>",
                            esc(stem),
                            f.svg(),
                            esc(&f.title)
                        );
                    }
                }
            }
        }
        s.push_str("</body></html>\n");
        s
    }

    pub fn markdown(&self) -> String {
        let mut s = format!("# {}\n\n", self.title);
        for sec in &self.sections {
            let _ = writeln!(s, "## {}\n", sec.title);
            for b in &sec.blocks {
                match b {
                    Block::Text(t) => {
                        let _ = writeln!(s, "{t}\n");
                    }
                    Block::Table(t) => {
                        let _ = writeln!(s, "**{}**\n", t.caption);
                        let _ = write!(s, "| {} |", t.row_heading);
                        for (_, h) in &t.columns {
                            let _ = write!(s, " {h} |");
                        }
                        s.push_str("\n|---|");
                        for _ in &t.columns {
                            s.push_str("---|");
                        }
                        s.push('\n');
                        for (key, cells) in &t.rows {
                            let _ = write!(s, "| {key} |");
                            for c in cells {
                                let _ = write!(s, " {c} |");
                            }
                            s.push('\n');
                        }
                        s.push('\n');
                    }
                    Block::Figure(f, stem) => {
                        let _ = writeln!(s, "![{}](figures/{stem}.svg)\n", f.title);
                    }
                }
            }
        }
        s
    }

    /// Writes `report.html`, `report.md` and `figures/*.svg|png` under `dir`, each atomically.
    pub fn write(&self, dir: &Path) -> std::io::Result<()> {
        let figs = dir.join("figures");
        std::fs::create_dir_all(&figs)?;
        for sec in &self.sections {
            for b in &sec.blocks {
                if let Block::Figure(f, stem) = b {
                    write_atomic(figs.join(format!("{stem}.svg")), f.svg().as_bytes())?;
                    f.png().save_png(&figs.join(format!("{stem}.png")))?;
                }
            }
        }
        write_atomic(dir.join("report.md"), self.markdown().as_bytes())?;
        write_atomic(dir.join("report.html"), self.html().as_bytes())
    }
}

/// `code` spans in running text become <code>; everything else is escaped.
fn inline_code_html(t: &str) -> String {
    let mut out = String::new();
    for (i, part) in t.split('`').enumerate() {
        if i % 2 == 1 {
            let _ = write!(out, "<code>{}</code>", esc(part));
        } else {
            out.push_str(&esc(part));
        }
    }
    out
}

/// The cells of one table row in the HTML written by [`Report::html`]: (column key, text).
/// For tests and tools that check a report against its `metrics.json`.
pub fn html_row(html: &str, table: &str, row: &str) -> Option<Vec<(String, String)>> {
    let t0 = html.find(&format!("<table id=\"{}\">", esc(table)))?;
    let t1 = t0 + html[t0..].find("</table>")?;
    let tab = &html[t0..t1];
    let r0 = tab.find(&format!("<tr data-row=\"{}\">", esc(row)))?;
    let r1 = r0 + tab[r0..].find("</tr>")?;
    let mut out = Vec::new();
    let mut rest = &tab[r0..r1];
    while let Some(p) = rest.find("<td data-col=\"") {
        rest = &rest[p + 14..];
        let q = rest.find('"')?;
        let col = rest[..q].to_string();
        let v0 = rest.find('>')? + 1;
        let v1 = rest.find("</td>")?;
        out.push((col, unesc(&rest[v0..v1])));
        rest = &rest[v1..];
    }
    Some(out)
}

fn unesc(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&amp;", "&")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn html_tables_read_back_cell_by_cell() {
        let r = Report {
            title: "R".into(),
            sections: vec![Section {
                title: "S".into(),
                blocks: vec![
                    Block::Text("run `seaway x` <now>".into()),
                    Block::Table(Table {
                        id: "case1".into(),
                        caption: "Case 1".into(),
                        row_heading: "method".into(),
                        columns: vec![("ar".into(), "AR".into()), ("afc".into(), "AFC (t)".into())],
                        rows: vec![
                            ("crl".into(), vec!["1.0 ± 0.1".into(), "2".into()]),
                            ("ddpg".into(), vec!["-3".into(), "<4>".into()]),
                        ],
                    }),
                ],
            }],
        };
        let h = r.html();
        assert!(h.contains("<code>seaway x</code> &lt;now&gt;"));
        assert_eq!(
            html_row(&h, "case1", "ddpg").unwrap(),
            vec![("ar".into(), "-3".into()), ("afc".into(), "<4>".into())]
        );
        assert!(html_row(&h, "case1", "a2c").is_none());
        assert!(r.markdown().contains("| crl | 1.0 ± 0.1 | 2 |"));
    }
}
