//! Grid layers through ndarray and through files: `.npy`, `.npz` and CSV grids written by the
//! one writer read back to the same bits; arrays of any layout become the same grid; every
//! malformed array file is refused with a message naming the file (and the element). numpy
//! itself reads and writes these files in `crates/cli/tests/numpy_files.rs`.

#![allow(clippy::unwrap_used, clippy::expect_used, reason = "tests")]

use std::path::Path;

use proptest::prelude::*;
use terrawatt_terrain::ndarray::{Array2, ShapeBuilder, s};
use terrawatt_terrain::{
    CLASS_RULE, Cell, ClassId, ELEVATION_RULE, Grid, GridLayer, TerrainError, read_grid, read_npy_grid, read_npz_grid,
    write_grid, write_npz,
};

fn bits(g: &Grid<f64>) -> Vec<u64> {
    g.as_slice().iter().map(|v| v.to_bits()).collect()
}

fn write_file(path: &Path, layer: GridLayer<'_>) {
    let mut bytes = Vec::new();
    write_grid(&mut bytes, path, layer, "values").unwrap();
    std::fs::write(path, bytes).unwrap();
}

/// Any f64 a layer may hold: finite of every magnitude, ±0, ±inf, NaN.
fn any_value() -> impl Strategy<Value = f64> + Clone {
    prop_oneof![
        8 => any::<f64>(),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NAN),
        1 => Just(-0.0),
        1 => -1e6f64..1e6,
    ]
}

fn grid_of<T: std::fmt::Debug>(value: impl Strategy<Value = T> + Clone) -> impl Strategy<Value = Grid<T>> {
    (1usize..12, 1usize..9)
        .prop_flat_map(move |(w, h)| proptest::collection::vec(value.clone(), w * h).prop_map(move |v| (w, h, v)))
        .prop_map(|(w, h, v)| Grid::from_vec(w, h, v).unwrap())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Written as .npy, .npz or CSV and read back, every value keeps its bits (NaN included:
    /// the CSV writer's `NaN` and the array's bytes both round-trip).
    #[test]
    fn number_layers_round_trip_bit_for_bit(grid in grid_of(any_value())) {
        let dir = tempfile::tempdir().unwrap();
        for name in ["g.npy", "g.NPY", "g.npz", "g.csv", "g.txt"] {
            let path = dir.path().join(name);
            write_file(&path, GridLayer::Number(&grid));
            let back = match name {
                "g.npz" => read_npz_grid(&path, "values", terrawatt_terrain::number_from_array).unwrap(),
                _ => read_grid(&path, terrawatt_terrain::ValueRule {
                    text: terrawatt_terrain::parse_number,
                    array: terrawatt_terrain::number_from_array,
                    member: "values",
                }).unwrap(),
            };
            prop_assert_eq!(back.shape(), grid.shape());
            let (a, b) = (bits(&back), bits(&grid));
            // NaN's payload is not kept by text; every other value is.
            for (x, y) in a.iter().zip(&b) {
                let nan = f64::from_bits(*y).is_nan();
                prop_assert!(x == y || (nan && f64::from_bits(*x).is_nan()), "{name}: {x:#x} vs {y:#x}");
            }
        }
    }

    /// Class maps keep every id through .npy (uint16), .npz and CSV.
    #[test]
    fn class_layers_round_trip(grid in grid_of((0u16..=u16::MAX).prop_map(ClassId))) {
        let dir = tempfile::tempdir().unwrap();
        for name in ["c.npy", "c.csv"] {
            let path = dir.path().join(name);
            write_file(&path, GridLayer::Class(&grid));
            prop_assert_eq!(&read_grid(&path, CLASS_RULE).unwrap(), &grid);
        }
        let path = dir.path().join("c.npz");
        let mut bytes = Vec::new();
        write_npz(&mut bytes, &[("classes", GridLayer::Class(&grid))]).unwrap();
        std::fs::write(&path, bytes).unwrap();
        prop_assert_eq!(&read_grid(&path, CLASS_RULE).unwrap(), &grid);
    }

    /// A grid and its array are the same values at the same `[y, x]`, whatever the array's
    /// memory order: C order moves without a copy, Fortran order and slices are copied.
    #[test]
    fn arrays_of_any_layout_give_the_same_grid(grid in grid_of(-1e3f64..1e3)) {
        let (w, h) = grid.shape();
        let c_order = grid.clone().into_array();
        for cell in [Cell::new(0, 0), Cell::new(w - 1, h - 1), Cell::new(w / 2, h / 3)] {
            prop_assert_eq!(c_order[[cell.y, cell.x]].to_bits(), grid[cell].to_bits());
            prop_assert_eq!(grid.view()[[cell.y, cell.x]].to_bits(), grid[cell].to_bits());
        }
        let mut fortran = Array2::zeros((h, w).f());
        fortran.assign(&c_order);
        prop_assert_eq!(&Grid::from_array(fortran).unwrap(), &grid);
        let transposed = Grid::from_array(c_order.t().to_owned()).unwrap();
        let view = transposed.view();
        prop_assert_eq!(view.t(), grid.view());
        prop_assert_eq!(&Grid::from_array_view(c_order.view()).unwrap(), &grid);
        // A slice of a bigger array (an offset into its buffer).
        let mut bigger = Array2::zeros((h + 2, w + 1));
        bigger.slice_mut(s![2.., 1..]).assign(&c_order);
        prop_assert_eq!(&Grid::from_array(bigger.slice_move(s![2.., 1..])).unwrap(), &grid);
    }
}

#[test]
fn the_array_of_a_grid_is_its_buffer() {
    let grid = Grid::from_vec(3, 2, vec![1.0f64, 2.0, 3.0, 4.0, 5.0, 6.0]).unwrap();
    let ptr = grid.as_slice().as_ptr();
    let array = grid.into_array();
    assert_eq!(array.dim(), (2, 3));
    assert_eq!(array.as_ptr(), ptr, "into_array moved the cells");
    let back = Grid::from_array(array).unwrap();
    assert_eq!(back.as_slice().as_ptr(), ptr, "from_array of a C-order array moved the cells");
    assert_eq!(back[Cell::new(2, 0)].to_bits(), 3f64.to_bits());
}

/// An `.npy` file by hand: numpy's format 1.0 header (padded to 64 bytes) and raw data.
fn npy_bytes(descr: &str, fortran: bool, shape: &str, data: &[u8]) -> Vec<u8> {
    let mut header = format!(
        "{{'descr': '{descr}', 'fortran_order': {}, 'shape': {shape}, }}",
        if fortran { "True" } else { "False" }
    );
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&u16::try_from(header.len()).unwrap().to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    out.extend_from_slice(data);
    out
}

fn read_classes(dir: &Path, bytes: &[u8]) -> Result<Grid<ClassId>, TerrainError> {
    let p = dir.join("c.npy");
    std::fs::write(&p, bytes).unwrap();
    read_npy_grid(&p, CLASS_RULE.array)
}

#[test]
fn class_maps_from_every_integer_dtype_byte_order_and_memory_order() {
    let dir = tempfile::tempdir().unwrap();
    let want = Grid::from_vec(3, 2, [0u16, 1, 2, 3, 4, 5].map(ClassId).to_vec()).unwrap();
    let c_order = [0u8, 1, 2, 3, 4, 5];
    for (descr, width) in
        [("|u1", 1), ("|i1", 1), ("<u2", 2), ("<i2", 2), ("<u4", 4), ("<i4", 4), ("<u8", 8), ("<i8", 8)]
    {
        let data: Vec<u8> =
            c_order.iter().flat_map(|&v| std::iter::once(v).chain(std::iter::repeat_n(0, width - 1))).collect();
        assert_eq!(read_classes(dir.path(), &npy_bytes(descr, false, "(2, 3)", &data)).unwrap(), want, "{descr}");
    }
    // Big-endian int32, Fortran order (columns first: 0 3 1 4 2 5).
    let data: Vec<u8> = [0u32, 3, 1, 4, 2, 5].iter().flat_map(|v| v.to_be_bytes()).collect();
    assert_eq!(read_classes(dir.path(), &npy_bytes(">i4", true, "(2, 3)", &data)).unwrap(), want);
    // Whole floats are class ids; bools are 0/1.
    let data: Vec<u8> = [0f64, 1.0, 2.0, 3.0, 4.0, 5.0].iter().flat_map(|v| v.to_le_bytes()).collect();
    assert_eq!(read_classes(dir.path(), &npy_bytes("<f8", false, "(2, 3)", &data)).unwrap(), want);
    let mask = read_classes(dir.path(), &npy_bytes("|b1", false, "(1, 3)", &[1, 0, 1])).unwrap();
    assert_eq!(mask.as_slice(), &[ClassId(1), ClassId(0), ClassId(1)]);
}

fn assert_refused(result: Result<Grid<ClassId>, TerrainError>, needle: &str) {
    let e = result.expect_err("an unreadable array must be refused").to_string();
    assert!(e.contains("c.npy") && e.contains(needle), "message {e:?} does not name the file and {needle:?}");
}

#[test]
fn malformed_array_files_are_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let f8 = |v: &[f64]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    assert_refused(
        read_classes(d, &npy_bytes("<f8", false, "(2, 3)", &f8(&[0.0, 1.0, 2.5, 3.0, 4.0, 5.0]))),
        "element [0, 2] (cell (2, 0)): value 2.5 is not an integer",
    );
    assert_refused(
        read_classes(d, &npy_bytes("<i8", false, "(1, 2)", &[[0u8; 8], (-3i64).to_le_bytes()].concat())),
        "element [0, 1] (cell (1, 0)): value -3 is negative",
    );
    assert_refused(
        read_classes(d, &npy_bytes("<i4", false, "(1, 1)", &70_000i32.to_le_bytes())),
        "too large for a class id",
    );
    assert_refused(read_classes(d, &npy_bytes("<f8", false, "(6,)", &f8(&[0.0; 6]))), "holds a 1-D array of shape [6]");
    assert_refused(read_classes(d, &npy_bytes("<f8", false, "(1, 2, 3)", &f8(&[0.0; 6]))), "holds a 3-D array");
    assert_refused(read_classes(d, &npy_bytes("<f8", false, "(0, 3)", &[])), "holds an empty 0×3 array");
    assert_refused(read_classes(d, &npy_bytes("<f2", false, "(1, 1)", &[0, 0])), "has dtype <f2, which is not read");
    assert_refused(read_classes(d, &npy_bytes("<c16", false, "(1, 1)", &[0; 16])), "has dtype <c16");
    assert_refused(
        read_classes(d, &npy_bytes("<f8", false, "(2, 3)", &f8(&[0.0; 5]))),
        "holds fewer values than its header's shape says",
    );
    assert_refused(read_classes(d, &npy_bytes("<f8", false, "(1, 1)", &f8(&[0.0; 2]))), "holds 8 bytes more");
    assert_refused(read_classes(d, b"\x93NUMPY\x01\x00\xff\x00{'descr'"), "is not a readable .npy array");
    assert_refused(read_classes(d, b"0,1\n2,3\n"), "is not a readable .npy array");
    // The cell limit is checked from the header, before the data is allocated or read.
    assert_refused(read_classes(d, &npy_bytes("<f8", false, "(100000, 100000)", &[])), "more than the limit");
}

#[test]
fn elevations_from_arrays_mark_nan_as_nodata() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("dem.npy");
    let data: Vec<u8> = [1.5f32, f32::NAN, -2.0, 0.25].iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(&p, npy_bytes("<f4", false, "(2, 2)", &data)).unwrap();
    let e = terrawatt_terrain::read_elevation(&p).unwrap();
    assert_eq!(e.nodata_cells, 1);
    assert_eq!(e.grid[Cell::new(0, 1)].to_bits(), (-2f64).to_bits());
    assert!(e.complete().unwrap_err().to_string().contains("nodata"));
    // inf is never a height.
    let data: Vec<u8> = [1.0f64, f64::INFINITY].iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(&p, npy_bytes("<f8", false, "(1, 2)", &data)).unwrap();
    let e = read_grid(&p, ELEVATION_RULE).unwrap_err().to_string();
    assert!(e.contains("element [0, 1]") && e.contains("infinite"), "{e}");
}

#[test]
fn npz_members_are_found_by_layer_and_a_missing_one_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("scene.npz");
    let classes = Grid::from_vec(2, 1, vec![ClassId(3), ClassId(4)]).unwrap();
    let dem = Grid::from_vec(2, 1, vec![0.5, 0.75]).unwrap();
    let mut bytes = Vec::new();
    write_npz(&mut bytes, &[("classes", GridLayer::Class(&classes)), ("elevation_m", GridLayer::Number(&dem))])
        .unwrap();
    std::fs::write(&p, bytes).unwrap();
    assert_eq!(read_grid(&p, CLASS_RULE).unwrap(), classes);
    assert_eq!(bits(&read_grid(&p, ELEVATION_RULE).unwrap()), bits(&dem));
    let e = read_npz_grid(&p, "energy_j_per_m", CLASS_RULE.array).unwrap_err().to_string();
    assert!(
        e.contains("scene.npz has no array named \"energy_j_per_m\" (it holds [\"classes\", \"elevation_m\"])"),
        "{e}"
    );
    std::fs::write(&p, b"PK\x03\x04 not really a zip").unwrap();
    let e = read_grid(&p, CLASS_RULE).unwrap_err().to_string();
    assert!(e.contains("scene.npz is not a readable .npz (zip) file"), "{e}");
}
