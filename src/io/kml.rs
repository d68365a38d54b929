//! `estimates.kml` (`fuse --format kml`): the estimate and the GPS fixes
//! for Google Earth and other KML viewers.
//!
//! Why: KML is what Google Earth and many GIS tools open directly. The
//! document (KML 2.2, WGS-84 `lon,lat` degrees with 8 decimals, no height:
//! the estimator is planar, so the track is clamped to the ground):
//! - a `Placemark` "estimate" with a `LineString` through every estimate row;
//! - a `Folder` "GPS fixes" with one `Placemark` per fix, a `Point`, and an
//!   `ExtendedData` with `t` (s, the log's clock), `hacc` (1-σ m, when the
//!   fix has it) and `rejected` (`true` when the navigation filter's gate
//!   rejected it), rejected fixes drawn with their own style.
//!
//! Text taken from the user (the log's name) is XML-escaped ([`escape`]).
use std::collections::BTreeSet;
use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};
use crate::io::geojson::deg8;
use crate::io::output::write_atomic;
use crate::io::MapExport;
use crate::log::GpsFix;
use crate::trajectory::StateRow;

/// `s` with the five XML special characters escaped, for element text and
/// attribute values alike.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

/// Writes the KML document (see the module doc) to `w`.
pub fn write_kml_to(
    w: &mut dyn Write,
    rows: &[StateRow],
    gps: &[GpsFix],
    rejected: &BTreeSet<usize>,
    name: &str,
) -> std::io::Result<()> {
    writeln!(w, r#"<?xml version="1.0" encoding="UTF-8"?>"#)?;
    writeln!(w, r#"<kml xmlns="http://www.opengis.net/kml/2.2">"#)?;
    writeln!(w, "<Document>")?;
    writeln!(w, "<name>{}</name>", escape(name))?;
    for (id, colour, scale) in [
        ("estimate", "ff0000ff", None),
        ("fix", "ffff8800", Some(0.5)),
        ("rejected", "ff00ffff", Some(0.7)),
    ] {
        // KML colours are aabbggrr.
        match scale {
            None => writeln!(
                w,
                "<Style id=\"{id}\"><LineStyle><color>{colour}</color><width>3</width></LineStyle></Style>"
            )?,
            Some(s) => writeln!(
                w,
                "<Style id=\"{id}\"><IconStyle><color>{colour}</color><scale>{s}</scale></IconStyle></Style>"
            )?,
        }
    }
    writeln!(
        w,
        "<Placemark><name>estimate</name><styleUrl>#estimate</styleUrl>"
    )?;
    writeln!(w, "<LineString><tessellate>1</tessellate><coordinates>")?;
    for r in rows
        .iter()
        .filter(|r| r.lat.is_finite() && r.lon.is_finite())
    {
        writeln!(w, "{},{}", deg8(r.lon), deg8(r.lat))?;
    }
    writeln!(w, "</coordinates></LineString></Placemark>")?;
    writeln!(w, "<Folder><name>GPS fixes</name>")?;
    for (i, g) in gps.iter().enumerate() {
        let rej = rejected.contains(&i);
        write!(
            w,
            "<Placemark><styleUrl>#{}</styleUrl><ExtendedData><Data name=\"t\"><value>{}</value></Data>",
            if rej { "rejected" } else { "fix" },
            g.t
        )?;
        if let Some(h) = g.hacc {
            write!(w, "<Data name=\"hacc\"><value>{h}</value></Data>")?;
        }
        writeln!(
            w,
            "<Data name=\"rejected\"><value>{rej}</value></Data></ExtendedData><Point><coordinates>{},{}</coordinates></Point></Placemark>",
            deg8(g.lon),
            deg8(g.lat)
        )?;
    }
    writeln!(w, "</Folder>")?;
    writeln!(w, "</Document>")?;
    writeln!(w, "</kml>")
}

/// Writes `estimates.kml` atomically (an existing file only with `force`).
pub fn write_kml(path: &Path, map: &MapExport, force: bool) -> Result<()> {
    write_atomic(path, force, |w| {
        write_kml_to(w, map.rows, map.gps, map.rejected, map.name).map_err(|e| Error::io(path, e))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_the_five_characters() {
        assert_eq!(
            escape(r#"a<b>&"c"'d'"#),
            "a&lt;b&gt;&amp;&quot;c&quot;&apos;d&apos;"
        );
    }

    #[test]
    fn a_name_with_markup_stays_text() {
        let rows = [StateRow {
            lat: 59.5,
            lon: 17.25,
            ..StateRow::default()
        }];
        let mut out = Vec::new();
        write_kml_to(&mut out, &rows, &[], &BTreeSet::new(), "runs/<a&b>").unwrap();
        let s = String::from_utf8(out).unwrap();
        assert!(s.contains("<name>runs/&lt;a&amp;b&gt;</name>"), "{s}");
        assert!(s.contains("\n17.25,59.5\n"), "{s}");
    }
}
