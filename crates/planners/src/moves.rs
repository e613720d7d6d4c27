//! The eight moves from an expanded cell, relaxed together: the searches' inner step.
//!
//! A search expands a cell `u` by offering each of its eight neighbours `v` the cost through
//! `u`. [`offers`] computes the eight offers at once, without a branch (so that the compiler
//! vectorises the arithmetic and the comparisons), and returns them with bit masks by direction
//! (bit `d` for the direction `d` of `link.rs`'s `to`): which moves are open, which offers are
//! below the neighbour's cost, and which equal it. A search then loops over the set bits only,
//! in the order of the directions (E, W, S, N, SE, NE, SW, NW): the same pushes in the same order
//! as relaxing the moves one by one, so the same results.

use crate::link::{Link, to};

/// Where the eight moves from a cell land in its 3×3 window of the padded storage (offsets from
/// its north-west neighbour, by direction), and how long they are.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Window {
    /// The window's length in the padded storage (three rows, less the parts outside the block).
    pub(crate) span: usize,
    /// The expanded cell's offset in its window.
    pub(crate) centre: usize,
    /// Each move's target, by direction.
    pub(crate) at: [usize; 8],
    /// Each move's length in metres, by direction.
    pub(crate) length_m: [f64; 8],
}

impl Window {
    /// The window in padded storage of row stride `stride`, cells of side `cell_size_m`.
    pub(crate) fn new(stride: usize, cell_size_m: f64) -> Self {
        let (centre, south) = (stride + 1, 2 * stride + 1);
        let (s, d) = (cell_size_m, cell_size_m * std::f64::consts::SQRT_2);
        Self {
            span: 2 * stride + 3,
            centre,
            at: [centre + 1, centre - 1, south, 1, south + 1, 2, south - 1, 0],
            length_m: [s, s, s, s, d, d, d, d],
        }
    }

    /// The values of a window's eight neighbours of its centre, by direction: three slices of
    /// three (three bounds checks, then fixed indices).
    #[inline(always)]
    fn around(&self, values: &[f64]) -> [f64; 8] {
        let s = self.centre - 1; // the row stride
        let (n, m, o) = (&values[..3], &values[s..s + 3], &values[2 * s..2 * s + 3]);
        // E, W, S, N, SE, NE, SW, NW (the order of `to`, and of `at`).
        [m[2], m[0], o[1], n[1], o[2], n[2], o[0], n[0]]
    }
}

/// A move's link at the cell it lands on (the direction back to the expanded cell), by the
/// move's direction.
pub(crate) const BACK: [Link; 8] =
    [to::WEST, to::EAST, to::NORTH, to::SOUTH, to::NORTH_WEST, to::SOUTH_WEST, to::NORTH_EAST, to::SOUTH_EAST];

/// The moves into the row above, as bits by direction.
pub(crate) const NORTHWARD: u32 = 1 << to::NORTH | 1 << to::NORTH_EAST | 1 << to::NORTH_WEST;

/// The moves into the row below, as bits by direction.
pub(crate) const SOUTHWARD: u32 = 1 << to::SOUTH | 1 << to::SOUTH_EAST | 1 << to::SOUTH_WEST;

/// What the eight moves from a cell offer its neighbours.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Offers {
    /// The cost through the move, by direction.
    pub(crate) cost_j: [f64; 8],
    /// The moves allowed: into a passable cell, and for a diagonal both cells sharing its
    /// corner passable (no corner cutting).
    pub(crate) open: u32,
    /// The open moves whose offer is below the neighbour's cost (without `REOPEN`, never a
    /// settled neighbour's: its cost is negated).
    pub(crate) lower: u32,
    /// The open moves whose offer equals the neighbour's cost (with `REOPEN`, its magnitude;
    /// bit for bit where the offer is above 0).
    pub(crate) same: u32,
}

/// The offers of the moves from a cell settled at `g_u`, in its window of the padded costs `cw`
/// and tentative costs `gw` (both `window.span` long); `energy(d, c_v)` is the energy of move
/// `d` between the cell and its neighbour of cost `c_v` (in the search's direction).
///
/// With `REOPEN`, an expanded neighbour's cost counts by its magnitude: an offer below it
/// reopens it, and one equal to it is a tie (the wide buckets of `stripes.rs`, where a cell may
/// be expanded before its cost is final). Without, an expanded neighbour is never offered less
/// and never ties (Dijkstra's order, where it is final).
#[inline(always)]
pub(crate) fn offers<const REOPEN: bool>(
    window: &Window,
    cw: &[f64],
    gw: &[f64],
    g_u: f64,
    energy: impl Fn(usize, f64) -> f64,
) -> Offers {
    let c = window.around(cw);
    // A graph's costs are finite and >= 0, or `inf` (impassable): `< inf` is `is_finite` there,
    // in one comparison that vectorises.
    let finite = bits(std::array::from_fn(|d| c[d] < f64::INFINITY));
    let open = finite & open_moves(finite);
    // A loop, not `array::from_fn`, whose closure is not inlined where the energy calls `hypot`
    // (gravity).
    let mut cost_j = [0.0; 8];
    #[allow(clippy::needless_range_loop, reason = "a plain counted loop, unrolled and vectorised")]
    for d in 0..8 {
        cost_j[d] = g_u + energy(d, c[d]);
    }
    let old = if REOPEN { window.around(gw).map(f64::abs) } else { window.around(gw) };
    // Offers are >= 0 and not NaN, so `==` is bit equality but for an offer of 0 to a settled
    // cell of cost 0 (stored as -0.0), which a search's tie rule rejects (ties count only
    // above 0).
    #[allow(clippy::float_cmp, reason = "exact ties, as above")]
    let same = bits(std::array::from_fn(|d| cost_j[d] == old[d]));
    Offers { cost_j, open, lower: open & bits(std::array::from_fn(|d| cost_j[d] < old[d])), same: open & same }
}

/// A reverse search's rule for an exact tie: an offer of `cost_j` equal to a cell's cost,
/// through the move whose link at the cell is `back`, keeps the smaller of `back` and the cell's
/// `link` (ties count only above 0, so the goal's own cost of 0 never re-links it). A cost-to-go
/// field's link is then the first direction, in the order of `to`, among the equally cheap next
/// moves, whatever order the frontier expanded them in (`stripes.rs` relies on it).
#[inline]
pub(crate) fn break_tie(cost_j: f64, back: Link, link: &mut Link) {
    if cost_j > 0.0 && back < *link {
        *link = back;
    }
}

/// The moves allowed from a cell whose neighbours `finite` (bits by direction) are passable:
/// the straight ones, and a diagonal where both cells sharing its corner are passable.
#[inline]
fn open_moves(finite: u32) -> u32 {
    let is = |d: Link| finite >> d & 1;
    let (e, w, s, n) = (is(to::EAST), is(to::WEST), is(to::SOUTH), is(to::NORTH));
    0b1111
        | (e & s) << to::SOUTH_EAST
        | (e & n) << to::NORTH_EAST
        | (w & s) << to::SOUTH_WEST
        | (w & n) << to::NORTH_WEST
}

/// Eight flags as the bits of a byte (flag `d` as bit `d`), without a branch or a shift each:
/// the flags' bytes as one word, each byte's low bit gathered into the top byte by a multiply
/// (bit `8d` times `2^(56 − 7d)` lands on bit `56 + d`; no two products share a bit, so nothing
/// carries).
#[inline]
fn bits(flags: [bool; 8]) -> u32 {
    let word = u64::from_le_bytes(flags.map(u8::from));
    #[allow(clippy::cast_possible_truncation, reason = "the top byte")]
    let byte = (word.wrapping_mul(0x0102_0408_1020_4080) >> 56) as u32;
    byte
}

/// The set bits of `mask`, lowest first.
#[inline]
pub(crate) fn each(mut mask: u32) -> impl Iterator<Item = usize> {
    std::iter::from_fn(move || {
        (mask != 0).then(|| {
            let d = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            d
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn bits_are_the_flags(flags in proptest::array::uniform8(any::<bool>())) {
            let slow = (0..8).filter(|&d| flags[d]).fold(0u32, |m, d| m | 1 << d);
            prop_assert_eq!(bits(flags), slow);
            prop_assert_eq!(each(slow).collect::<Vec<_>>(), (0..8).filter(|&d| flags[d]).collect::<Vec<_>>());
        }
    }

    /// A cost of a graph (finite and >= 0, or impassable) or a tentative cost (unreached,
    /// settled and negated, or reached), from a small set so that ties occur.
    fn cost() -> impl Strategy<Value = f64> {
        prop_oneof![Just(f64::INFINITY), (1u32..6).prop_map(f64::from)]
    }

    fn tentative() -> impl Strategy<Value = f64> {
        prop_oneof![Just(f64::INFINITY), (0u32..12).prop_map(|g| -f64::from(g)), (1u32..12).prop_map(f64::from)]
    }

    proptest! {
        /// The masks against the moves taken one at a time, as the searches did before (with
        /// `reopen`, against an expanded neighbour's cost by its magnitude).
        #[test]
        fn offers_are_the_moves_one_by_one(
            stride in 3usize..6,
            costs in proptest::collection::vec(cost(), 17),
            tentatives in proptest::collection::vec(tentative(), 17),
            g_u in (0u32..4).prop_map(f64::from),
            reopen: bool,
        ) {
            let window = Window::new(stride, 1.0);
            let cw = &costs[..window.span];
            let energy = |d: usize, c_v: f64| 0.5 * (c_v + cw[window.centre]) * window.length_m[d];
            let (o, gw) = if reopen {
                let o = offers::<true>(&window, cw, &tentatives[..window.span], g_u, energy);
                (o, tentatives[..window.span].iter().map(|g| g.abs()).collect::<Vec<_>>())
            } else {
                (offers::<false>(&window, cw, &tentatives[..window.span], g_u, energy), tentatives[..window.span].to_vec())
            };
            let passable = |d: usize| cw[window.at[d]].is_finite();
            for d in 0..8 {
                let corner = match d {
                    4 => passable(0) && passable(2),
                    5 => passable(0) && passable(3),
                    6 => passable(1) && passable(2),
                    7 => passable(1) && passable(3),
                    _ => true,
                };
                let open = passable(d) && corner;
                let g = g_u + energy(d, cw[window.at[d]]);
                prop_assert_eq!(o.open >> d & 1 == 1, open, "open {}", d);
                prop_assert_eq!(o.lower >> d & 1 == 1, open && g < gw[window.at[d]], "lower {}", d);
                let tie = open && g > 0.0 && g.to_bits() == gw[window.at[d]].to_bits();
                prop_assert!(o.same >> d & 1 == 1 || !tie, "same {}", d);
                prop_assert!(o.same >> d & 1 == 0 || (open && (tie || g == 0.0)), "same {}", d);
                if open {
                    prop_assert_eq!(o.cost_j[d].to_bits(), g.to_bits(), "cost {}", d);
                }
            }
        }
    }

    #[test]
    fn moves_land_where_their_links_point_back_from() {
        let stride = 7;
        let window = Window::new(stride, 1.0);
        let u = window.centre;
        for (d, (&at, &back)) in window.at.iter().zip(&BACK).enumerate() {
            assert_eq!(crate::link::linked(at, back, stride), u, "direction {d}");
            let link = Link::try_from(d).unwrap_or_else(|_| unreachable!("8 directions"));
            assert_eq!(at, crate::link::linked(u, link, stride), "direction {d}");
            let expected = if NORTHWARD >> d & 1 == 1 {
                0
            } else if SOUTHWARD >> d & 1 == 1 {
                2
            } else {
                1
            };
            assert_eq!(at / stride, expected, "direction {d}");
        }
    }
}
