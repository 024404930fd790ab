//! Readers for rock shapes given as point clouds or meshes: Wavefront OBJ (`v` lines), STL
//! (ASCII or binary) and plain XYZ text (three numbers a line). Only the points are used: the
//! rock is their convex hull. Coordinates are taken as metres times `unit_scale`.

use super::V3;
use std::path::Path;

/// Read the points of an OBJ, STL or XYZ file (chosen by extension), scaled to metres by
/// `unit_scale` (1.0 for metres, 1e-3 for millimetres).
pub fn read_points(path: &Path, unit_scale: f64) -> Result<Vec<V3>, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let pts = match ext.as_str() {
        "obj" => parse_obj(&String::from_utf8_lossy(&bytes))?,
        "stl" => parse_stl(&bytes)?,
        "xyz" | "txt" | "csv" => parse_xyz(&String::from_utf8_lossy(&bytes))?,
        _ => {
            return Err(format!(
                "{}: unknown shape format (use .obj, .stl or .xyz)",
                path.display()
            ))
        }
    };
    if pts.is_empty() {
        return Err(format!("{}: no points found", path.display()));
    }
    Ok(pts.into_iter().map(|p| p * unit_scale).collect())
}

fn parse_floats(words: &[&str], line: usize) -> Result<V3, String> {
    if words.len() < 3 {
        return Err(format!("line {line}: expected three coordinates"));
    }
    let mut v = [0.0; 3];
    for k in 0..3 {
        v[k] = words[k]
            .trim_matches(',')
            .parse::<f64>()
            .map_err(|_| format!("line {line}: '{}' is not a number", words[k]))?;
        if !v[k].is_finite() {
            return Err(format!("line {line}: non-finite coordinate"));
        }
    }
    Ok(V3::new(v[0], v[1], v[2]))
}

/// Points of the `v x y z` lines of an OBJ file.
pub fn parse_obj(text: &str) -> Result<Vec<V3>, String> {
    let mut pts = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let w: Vec<&str> = line.split_whitespace().collect();
        if w.first() == Some(&"v") {
            pts.push(parse_floats(&w[1..], i + 1)?);
        }
    }
    Ok(pts)
}

/// Points of an XYZ file: three numbers per line, separated by spaces or commas; `#` comments.
pub fn parse_xyz(text: &str) -> Result<Vec<V3>, String> {
    let mut pts = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").replace(',', " ");
        let w: Vec<&str> = line.split_whitespace().collect();
        if w.is_empty() {
            continue;
        }
        pts.push(parse_floats(&w, i + 1)?);
    }
    Ok(pts)
}

/// Triangle vertices of an ASCII or binary STL file.
pub fn parse_stl(bytes: &[u8]) -> Result<Vec<V3>, String> {
    let head = String::from_utf8_lossy(&bytes[..bytes.len().min(512)]).to_string();
    if head.trim_start().starts_with("solid") && head.contains("facet") {
        let text = String::from_utf8_lossy(bytes);
        let mut pts = Vec::new();
        for (i, line) in text.lines().enumerate() {
            let w: Vec<&str> = line.split_whitespace().collect();
            if w.first() == Some(&"vertex") {
                pts.push(parse_floats(&w[1..], i + 1)?);
            }
        }
        return Ok(pts);
    }
    if bytes.len() < 84 {
        return Err("STL file too short".into());
    }
    let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
    if bytes.len() < 84 + 50 * n {
        return Err(format!(
            "binary STL declares {n} triangles but is truncated"
        ));
    }
    let f =
        |o: usize| f32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]) as f64;
    let mut pts = Vec::with_capacity(3 * n);
    for t in 0..n {
        let base = 84 + 50 * t + 12;
        for k in 0..3 {
            let o = base + 12 * k;
            let p = V3::new(f(o), f(o + 4), f(o + 8));
            if !p.iter().all(|x| x.is_finite()) {
                return Err(format!("binary STL triangle {t}: non-finite coordinate"));
            }
            pts.push(p);
        }
    }
    Ok(pts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn obj_and_ascii_stl_give_their_vertices() {
        let obj = "# cube\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\n";
        assert_eq!(parse_obj(obj).unwrap().len(), 4);
        let stl = "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n";
        let p = parse_stl(stl.as_bytes()).unwrap();
        assert_eq!(p.len(), 3);
        assert_eq!(p[1], V3::new(1.0, 0.0, 0.0));
        assert!(parse_obj("v 1 2 x\n").is_err());
    }

    #[test]
    fn binary_stl_round_trips() {
        let mut b = vec![0u8; 80];
        b.extend_from_slice(&1u32.to_le_bytes());
        b.extend_from_slice(&[0u8; 12]);
        for v in [[0.0f32, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 3.0, 0.5]] {
            for x in v {
                b.extend_from_slice(&x.to_le_bytes());
            }
        }
        b.extend_from_slice(&[0u8; 2]);
        let p = parse_stl(&b).unwrap();
        assert_eq!(p[2], V3::new(0.0, 3.0, 0.5));
        assert!(parse_stl(&b[..100]).is_err());
    }
}
