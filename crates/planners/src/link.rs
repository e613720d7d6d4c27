//! A field's link: which of its 8 neighbours a cell's predecessor or successor is. Shared by
//! the searches (`search.rs`, `stripes.rs`) and the move tables (`moves.rs`), and importing
//! none of them.

/// A field's link: which of its 8 neighbours a cell's predecessor (forward search) or successor
/// (reverse) is, one byte per cell rather than a 4-byte index (less memory for the search to
/// write and the caches to hold), [`NO_LINK`] for none; [`linked`] follows it.
pub(crate) type Link = u8;

/// The links' directions (y grows southwards, down the rows).
pub(crate) mod to {
    use super::Link;
    pub(crate) const EAST: Link = 0;
    pub(crate) const WEST: Link = 1;
    pub(crate) const SOUTH: Link = 2;
    pub(crate) const NORTH: Link = 3;
    pub(crate) const SOUTH_EAST: Link = 4;
    pub(crate) const NORTH_EAST: Link = 5;
    pub(crate) const SOUTH_WEST: Link = 6;
    pub(crate) const NORTH_WEST: Link = 7;
}

/// No link (the source, or a cell not reached).
pub(crate) const NO_LINK: Link = Link::MAX;

/// The padded index that `link` at padded index `i` points to, in storage of row stride
/// `stride`. `link` must not be [`NO_LINK`].
#[inline]
pub(crate) fn linked(i: usize, link: Link, stride: usize) -> usize {
    i.wrapping_add_signed(link_offset(link, stride))
}

/// The index offset from a cell to the neighbour `link` points to, in row-major storage of
/// row stride `stride`. `link` must not be [`NO_LINK`].
#[inline]
pub(crate) fn link_offset(link: Link, stride: usize) -> isize {
    let s = stride.cast_signed();
    match link {
        to::EAST => 1,
        to::WEST => -1,
        to::SOUTH => s,
        to::NORTH => -s,
        to::SOUTH_EAST => s + 1,
        to::NORTH_EAST => 1 - s,
        to::SOUTH_WEST => s - 1,
        _ => -s - 1, // to::NORTH_WEST
    }
}
