//! VTK XML unstructured-grid snapshots (.vtu) of the cells as VTK_POLYHEDRON (type 42) cells,
//! with per-cell velocity (m/s), fragment id, rock id, volume (m³) and mean bond damage. ParaView opens
//! them directly. The format is ASCII so the files diff and inspect easily.

use crate::dem::Engine;
use crate::rock::fragments::labels;
use std::fmt::Write as _;
use std::path::Path;

/// The .vtu text of the engine's present state.
pub fn vtu_string(e: &Engine) -> String {
    let b = &e.bodies;
    let n = b.len();
    let frag = labels(n, &e.bonds);
    let damage = e.bonds.damage_per_body(n);
    let mut points = String::new();
    let mut conn = String::new();
    let mut offsets = String::new();
    let mut faces = String::new();
    let mut faceoffsets = String::new();
    let mut types = String::new();
    let (mut npts, mut nconn, mut nfaces) = (0usize, 0usize, 0usize);
    for i in 0..n {
        let s = &e.shapes.shapes[b.shape[i] as usize];
        let r = b.quat[i].to_rotation_matrix();
        for v in &s.poly.vertices {
            let w = r * (v * b.scale[i]) + b.pos[i];
            let _ = writeln!(points, "{:.9e} {:.9e} {:.9e}", w.x, w.y, w.z);
        }
        let nv = s.poly.vertices.len();
        for k in 0..nv {
            let _ = write!(conn, "{} ", npts + k);
        }
        conn.push('\n');
        nconn += nv;
        let _ = writeln!(offsets, "{nconn}");
        let _ = write!(faces, "{} ", s.poly.faces.len());
        nfaces += 1;
        for f in &s.poly.faces {
            let _ = write!(faces, "{} ", f.verts.len());
            nfaces += 1 + f.verts.len();
            for &v in &f.verts {
                let _ = write!(faces, "{} ", npts + v);
            }
        }
        faces.push('\n');
        let _ = writeln!(faceoffsets, "{nfaces}");
        types.push_str("42\n");
        npts += nv;
    }
    let mut cell_data = String::new();
    let _ = writeln!(
        cell_data,
        "<DataArray type=\"Float64\" Name=\"velocity\" NumberOfComponents=\"3\" format=\"ascii\">"
    );
    for v in &b.vel {
        let _ = writeln!(cell_data, "{:.6e} {:.6e} {:.6e}", v.x, v.y, v.z);
    }
    let _ = writeln!(cell_data, "</DataArray>");
    let mut ints = |name: &str, vals: &mut dyn Iterator<Item = usize>| {
        let _ = writeln!(
            cell_data,
            "<DataArray type=\"Int32\" Name=\"{name}\" format=\"ascii\">"
        );
        for v in vals {
            let _ = writeln!(cell_data, "{v}");
        }
        let _ = writeln!(cell_data, "</DataArray>");
    };
    ints("fragment_id", &mut frag.iter().copied());
    ints("rock_id", &mut b.rock.iter().map(|&r| r as usize));
    let volumes: Vec<f64> = (0..n)
        .map(|i| e.shapes.shapes[b.shape[i] as usize].volume * b.scale[i].powi(3))
        .collect();
    for (name, vals) in [("cell_volume", &volumes), ("damage", &damage)] {
        let _ = writeln!(
            cell_data,
            "<DataArray type=\"Float64\" Name=\"{name}\" format=\"ascii\">"
        );
        for v in vals {
            let _ = writeln!(cell_data, "{v:.12e}");
        }
        let _ = writeln!(cell_data, "</DataArray>");
    }
    format!(
        "<?xml version=\"1.0\"?>\n\
<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n\
<UnstructuredGrid>\n\
<Piece NumberOfPoints=\"{npts}\" NumberOfCells=\"{n}\">\n\
<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n{points}</DataArray>\n</Points>\n\
<Cells>\n\
<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n{conn}</DataArray>\n\
<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n{offsets}</DataArray>\n\
<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n{types}</DataArray>\n\
<DataArray type=\"Int64\" Name=\"faces\" format=\"ascii\">\n{faces}</DataArray>\n\
<DataArray type=\"Int64\" Name=\"faceoffsets\" format=\"ascii\">\n{faceoffsets}</DataArray>\n\
</Cells>\n\
<CellData Scalars=\"damage\" Vectors=\"velocity\">\n{cell_data}</CellData>\n\
</Piece>\n</UnstructuredGrid>\n</VTKFile>\n"
    )
}

/// Write the engine's present state to `path` as .vtu.
pub fn write_vtu(e: &Engine, path: &Path) -> Result<(), String> {
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir)
                .map_err(|er| format!("cannot create {}: {er}", dir.display()))?;
        }
    }
    std::fs::write(path, vtu_string(e))
        .map_err(|er| format!("cannot write {}: {er}", path.display()))
}
