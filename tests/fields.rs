//! The cohesive FEM's station fields as a user opens them (issue 22 item 7):
//! real cells (VTK biquadratic quads in VTK's node order) with p on every
//! node and no NaN, the crack faces as a second block listed in the .pvd,
//! units in the array names, and the logarithmic pressure maps.
//!
//! The crack-path solver's stations (issue 23): one per remesh, its P2
//! mesh as VTK quadratic triangles (22) with u and σ₁, the crack as a
//! second block of quadratic edges (21) with the opening, and the σ₁ map
//! with the crack drawn over it.
//!
//! With `RUPTURE_VTK_PYTHON` (an interpreter with the `vtk` package;
//! `.ci/run` sets it to its venv) VTK's own reader reads the files and
//! `vtkContourFilter` contours p (`tests/fields_vtk.py`); without it that
//! part says it is skipped.

#[path = "common/binary.rs"]
mod binary;
use binary::{Scratch, rupture, text};

use std::path::Path;
use vtkio::model::{Attribute, CellType, DataSet, Piece, UnstructuredGridPiece, VertexNumbers};

fn piece(path: &Path) -> UnstructuredGridPiece {
    let vtk = vtkio::Vtk::import(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let DataSet::UnstructuredGrid { mut pieces, .. } = vtk.data else {
        panic!("{}: not an unstructured grid", path.display());
    };
    let Piece::Inline(p) = pieces.remove(0) else {
        panic!("{}: not an inline piece", path.display());
    };
    *p
}

fn point_array(p: &UnstructuredGridPiece, name: &str) -> Vec<f64> {
    p.data
        .point
        .iter()
        .find_map(|a| match a {
            Attribute::DataArray(d) if d.name == name => d.data.clone().into_vec::<f64>(),
            _ => None,
        })
        .unwrap_or_else(|| panic!("no point array {name}"))
}

/// The cells of a piece as (type, node list).
fn cells(p: &UnstructuredGridPiece) -> Vec<(CellType, Vec<usize>)> {
    let VertexNumbers::XML {
        connectivity,
        offsets,
    } = &p.cells.cell_verts
    else {
        panic!("not XML connectivity");
    };
    let mut start = 0;
    offsets
        .iter()
        .zip(&p.cells.types)
        .map(|(&end, &t)| {
            let nodes = connectivity[start as usize..end as usize]
                .iter()
                .map(|&i| i as usize)
                .collect();
            start = end;
            (t, nodes)
        })
        .collect()
}

/// Distinct colours of a PNG (a blank image has one or two).
fn png_colours(path: &Path) -> usize {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut reader = png::Decoder::new(file).read_info().expect("a PNG");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("a frame");
    let px = info.color_type.samples();
    let mut colours: Vec<&[u8]> = buf[..info.buffer_size()].chunks(px).collect();
    colours.sort_unstable();
    colours.dedup();
    colours.len()
}

#[test]
fn cohesive_stations_are_biquadratic_cells_with_crack_faces_and_pressure_maps() {
    let dir = Scratch::new("fields", "kgd");
    let out = dir.join("run");
    let o = rupture(&[
        "run",
        "kgd_cohesive_smoke",
        "--out",
        out.to_str().unwrap(),
        "--set",
        "drive.end_time=2.0",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let fields = out.join("fields");
    let pvd = std::fs::read_to_string(fields.join("stations.pvd")).unwrap();
    assert!(pvd.contains("part=\"0\" file=\"station_000.vtu\""), "{pvd}");
    assert!(pvd.contains("part=\"1\" file=\"crack_000.vtu\""), "{pvd}");

    let station = piece(&fields.join("station_000.vtu"));
    let pts = station.points.clone().into_vec::<f64>().unwrap();
    let xy = |n: usize| (pts[3 * n], pts[3 * n + 1]);
    let cs = cells(&station);
    // One biquadratic quad per element: the node grid is (2 nex + 1) × (2 ney + 1).
    let distinct = |k: usize| {
        let mut v: Vec<u64> = (0..pts.len() / 3)
            .map(|n| pts[3 * n + k].to_bits())
            .collect();
        v.sort_unstable();
        v.dedup();
        v.len()
    };
    let (gx, gy) = (distinct(0), distinct(1));
    assert_eq!(cs.len(), (gx - 1) / 2 * ((gy - 1) / 2));
    assert!(
        cs.iter()
            .all(|(t, n)| *t == CellType::BiquadraticQuad && n.len() == 9)
    );
    let p = point_array(&station, "p_Pa");
    assert!(p.iter().all(|v| v.is_finite()), "p_Pa has NaN or inf");
    assert_eq!(point_array(&station, "u_m").len(), 3 * pts.len() / 3);
    for (_, n) in &cs {
        // VTK's order: corners counter-clockwise from the lower left, the
        // mid-sides of edges 0-1, 1-2, 2-3, 3-0 at the edge midpoints, the centre.
        let c: Vec<(f64, f64)> = n.iter().map(|&k| xy(k)).collect();
        let (x0, y0, x1, y1) = (c[0].0, c[0].1, c[2].0, c[2].1);
        assert!(x1 > x0 && y1 > y0);
        assert_eq!([c[1], c[3]], [(x1, y0), (x0, y1)]);
        let mid = |a: (f64, f64), b: (f64, f64)| (0.5 * (a.0 + b.0), 0.5 * (a.1 + b.1));
        for (m, (a, b)) in [(4, (0, 1)), (5, (1, 2)), (6, (2, 3)), (7, (3, 0))] {
            let (e, g) = (mid(c[a], c[b]), c[m]);
            assert!(
                (e.0 - g.0).abs() < 1e-12 && (e.1 - g.1).abs() < 1e-12,
                "{c:?}"
            );
            // p at a mid-side node is the Q4 field there: the mean of the edge's corners.
            let want = 0.5 * (p[n[a]] + p[n[b]]);
            assert!((p[n[m]] - want).abs() <= 1e-12 * want.abs().max(1.0));
        }
        let want = 0.25 * (p[n[0]] + p[n[1]] + p[n[2]] + p[n[3]]);
        assert!((p[n[8]] - want).abs() <= 1e-12 * want.abs().max(1.0));
    }

    let crack = piece(&fields.join("crack_000.vtu"));
    let cc = cells(&crack);
    assert!(!cc.is_empty());
    let cpts = crack.points.clone().into_vec::<f64>().unwrap();
    for (t, n) in &cc {
        assert_eq!(*t, CellType::QuadraticEdge);
        let x = |k: usize| cpts[3 * n[k]];
        assert!(x(0) < x(2) && x(2) < x(1), "ends, then the mid-side node");
        assert!(
            n.iter().all(|&k| cpts[3 * k + 1] == 0.0),
            "on the crack line y = 0"
        );
    }
    let w = point_array(&crack, "opening_m");
    assert!(w[0] > 0.0, "the mouth is open");
    point_array(&crack, "p_Pa");

    let map = out.join("maps/p_000.png");
    assert!(png_colours(&map) > 10, "{} looks blank", map.display());

    vtk_check(&[
        fields.join("station_000.vtu").display().to_string(),
        fields.join("crack_000.vtu").display().to_string(),
        cs.len().to_string(),
        cc.len().to_string(),
    ]);
}

/// Run `rupture fields_vtk.py ARGS` with `RUPTURE_VTK_PYTHON`, or say it is skipped.
fn vtk_check(args: &[String]) {
    let Some(python) = std::env::var_os("RUPTURE_VTK_PYTHON") else {
        eprintln!(
            "skipped: set RUPTURE_VTK_PYTHON to a Python with vtk (.ci/run does) for the VTK reader check"
        );
        return;
    };
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fields_vtk.py");
    let o = std::process::Command::new(&python)
        .arg(&script)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("RUPTURE_VTK_PYTHON={python:?} does not start: {e}"));
    assert!(o.status.success(), "VTK check: {}", text(&o));
    eprintln!("VTK: {}", String::from_utf8_lossy(&o.stdout).trim());
}

/// `crack_path_kink`: a station after every remesh (the .pvd timestep is the
/// number of advances before it), each a P2 mesh of quadratic triangles
/// whose mid-side nodes sit at the edge midpoints, with u_m and σ₁, and a
/// crack block of quadratic edges whose opening is positive (the crack is
/// open under tension) and whose length grows by the advances; a σ₁ map per
/// station that is not blank.
#[test]
fn crack_path_stations_are_quadratic_triangles_with_the_crack_and_a_stress_map() {
    let dir = Scratch::new("fields", "crack-path");
    let out = dir.join("run");
    let o = rupture(&[
        "run",
        "crack_path_kink",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let fields = out.join("fields");
    let pvd = std::fs::read_to_string(fields.join("stations.pvd")).unwrap();
    let rows = std::fs::read_to_string(out.join("crack_path.csv")).unwrap();
    let advances = rows.lines().count() - 1;
    assert!(advances >= 4, "{rows}");
    // The initial mesh, then one remesh per cascade iteration.
    let stations = pvd.matches("part=\"0\"").count();
    assert!(stations >= 3, "{pvd}");
    assert!(pvd.contains("timestep=\"0\" group=\"\" part=\"0\" file=\"station_000.vtu\""));
    assert!(pvd.contains(&format!(
        "timestep=\"{advances}\" group=\"\" part=\"1\" file=\"crack_{:03}.vtu\"",
        stations - 1
    )));
    let mut lengths = Vec::new();
    for k in [0, stations - 1] {
        let station = piece(&fields.join(format!("station_{k:03}.vtu")));
        let pts = station.points.clone().into_vec::<f64>().unwrap();
        let xy = |n: usize| [pts[3 * n], pts[3 * n + 1]];
        let cs = cells(&station);
        assert!(cs.len() > 1000, "{} cells", cs.len());
        for (t, n) in &cs {
            assert_eq!(*t, CellType::QuadraticTriangle);
            let c: Vec<[f64; 2]> = n.iter().map(|&i| xy(i)).collect();
            let area = (c[1][0] - c[0][0]) * (c[2][1] - c[0][1])
                - (c[2][0] - c[0][0]) * (c[1][1] - c[0][1]);
            assert!(area > 0.0, "counter-clockwise corners");
            for (m, (a, b)) in [(3, (0, 1)), (4, (1, 2)), (5, (2, 0))] {
                let mid = [0.5 * (c[a][0] + c[b][0]), 0.5 * (c[a][1] + c[b][1])];
                assert!((mid[0] - c[m][0]).abs() < 1e-12 && (mid[1] - c[m][1]).abs() < 1e-12);
            }
        }
        assert_eq!(point_array(&station, "u_m").len(), pts.len());
        let s1 = point_array(&station, "sigma1_Pa");
        assert!(s1.iter().all(|v| v.is_finite()));
        let crack = piece(&fields.join(format!("crack_{k:03}.vtu")));
        let cc = cells(&crack);
        let cpts = crack.points.clone().into_vec::<f64>().unwrap();
        let w = point_array(&crack, "opening_m");
        let mut length = 0.0;
        for (t, n) in &cc {
            assert_eq!(*t, CellType::QuadraticEdge);
            let p = |i: usize| [cpts[3 * n[i]], cpts[3 * n[i] + 1]];
            length += (p(1)[0] - p(0)[0]).hypot(p(1)[1] - p(0)[1]);
            assert!(w[n[2]] > 0.0, "open at every mid-side node");
        }
        lengths.push(length);
        assert!(png_colours(&out.join(format!("maps/sigma1_{k:03}.png"))) > 10);
        if k == stations - 1 {
            vtk_check(&[
                "--triangles".into(),
                fields
                    .join(format!("station_{k:03}.vtu"))
                    .display()
                    .to_string(),
                fields
                    .join(format!("crack_{k:03}.vtu"))
                    .display()
                    .to_string(),
                cs.len().to_string(),
                cc.len().to_string(),
            ]);
        }
    }
    // The notch is 2 m long; each advance adds Δs = 0.2 m.
    assert!((lengths[0] - 2.0).abs() < 1e-9, "{lengths:?}");
    assert!(
        (lengths[1] - (2.0 + 0.2 * advances as f64)).abs() < 1e-9,
        "{lengths:?}"
    );
}

/// `crack_path_saturated`: the stations of the saturated crack-path model
/// carry the pore pressure p_Pa on every point of the P2 mesh (P1: a
/// mid-side node holds the mean of its edge's corners), the effective
/// stress and u_m; VTK's own reader reads them and contours p; each
/// station has a pressure map with the crack drawn over it (not blank), and
/// `tip.csv` has one row per advance with finite mouth and tip pressures.
#[test]
fn crack_path_saturated_stations_carry_the_pore_pressure() {
    let dir = Scratch::new("fields", "crack-path-saturated");
    let out = dir.join("run");
    let o = rupture(&[
        "run",
        "crack_path_saturated",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let tip = std::fs::read_to_string(out.join("tip.csv")).unwrap();
    let mut lines = tip.lines();
    assert_eq!(
        lines.next(),
        Some("step,advance,time,tip,x,y,angle_deg,mouth_pressure,tip_pressure")
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let path = std::fs::read_to_string(out.join("crack_path.csv")).unwrap();
    assert_eq!(rows.len(), path.lines().count() - 1, "one row per advance");
    assert!(rows.len() >= 2);
    assert!(
        rows.iter().all(|r| r[7].is_finite() && r[8].is_finite()),
        "{tip}"
    );
    let fields = out.join("fields");
    let pvd = std::fs::read_to_string(fields.join("stations.pvd")).unwrap();
    let stations = pvd.matches("part=\"0\"").count();
    assert!(stations >= 2, "{pvd}");
    for k in 0..stations {
        let station = piece(&fields.join(format!("station_{k:03}.vtu")));
        let pts = station.points.clone().into_vec::<f64>().unwrap();
        let p = point_array(&station, "p_Pa");
        assert_eq!(p.len(), pts.len() / 3);
        assert!(p.iter().all(|v| v.is_finite()));
        let cs = cells(&station);
        for (t, n) in &cs {
            assert_eq!(*t, CellType::QuadraticTriangle);
            for (m, (a, b)) in [(3, (0, 1)), (4, (1, 2)), (5, (2, 0))] {
                let want = 0.5 * (p[n[a]] + p[n[b]]);
                assert!((p[n[m]] - want).abs() <= 1e-9 * want.abs().max(1.0));
            }
        }
        assert_eq!(point_array(&station, "u_m").len(), pts.len());
        point_array(&station, "sigma1_Pa");
        assert!(png_colours(&out.join(format!("maps/p_{k:03}.png"))) > 10);
        let crack = piece(&fields.join(format!("crack_{k:03}.vtu")));
        let cc = cells(&crack);
        if k == stations - 1 {
            for scalar in ["p_Pa", "sigma1_Pa"] {
                vtk_check(&[
                    "--triangles".into(),
                    "--scalar".into(),
                    scalar.into(),
                    fields
                        .join(format!("station_{k:03}.vtu"))
                        .display()
                        .to_string(),
                    fields
                        .join(format!("crack_{k:03}.vtu"))
                        .display()
                        .to_string(),
                    cs.len().to_string(),
                    cc.len().to_string(),
                ]);
            }
        }
    }
}
