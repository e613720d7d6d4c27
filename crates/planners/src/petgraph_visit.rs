//! petgraph's visit traits for [`GridGraph`], so that `petgraph::algo::dijkstra`, `astar`,
//! `bellman_ford`… run on the implicit grid without materialising an edge list.
//!
//! Nodes are row-major cell indices (`usize`); an edge is `(source, target)` with its move
//! energy in J as weight (directed when the graph has gravity). Neighbours are generated on the
//! fly by the same move rule as the purpose-built search, so both see exactly the same graph.
//!
//! ```
//! use terrawatt_energy::EnergyGrid;
//! use petgraph::visit::EdgeRef;
//! use terrawatt_planners::GridGraph;
//! use terrawatt_terrain::Cell;
//!
//! let graph = GridGraph::new(&EnergyGrid::uniform(4, 3, 10.0).unwrap(), 1.0).unwrap();
//! let start = graph.index_of(Cell::new(0, 0)).unwrap();
//! let goal = graph.index_of(Cell::new(3, 2)).unwrap();
//! let costs = petgraph::algo::dijkstra(&graph, start, Some(goal), |e| *e.weight());
//! let fast = terrawatt_planners::dijkstra(&graph, Cell::new(0, 0), Cell::new(3, 2)).unwrap();
//! assert!((costs[&goal] - fast.cost_j).abs() < 1e-9);
//! ```

use fixedbitset::FixedBitSet;
use petgraph::visit::{
    Data, EdgeRef, GraphBase, IntoEdgeReferences, IntoEdges, IntoNeighbors, IntoNodeIdentifiers, NodeCount,
    NodeIndexable, Visitable,
};

use crate::GridGraph;

/// An edge of the implicit grid: a legal move with its energy in J.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridEdge {
    source: usize,
    target: usize,
    energy_j: f64,
}

impl EdgeRef for GridEdge {
    type NodeId = usize;
    type EdgeId = (usize, usize);
    type Weight = f64;

    fn source(&self) -> usize {
        self.source
    }

    fn target(&self) -> usize {
        self.target
    }

    fn weight(&self) -> &f64 {
        &self.energy_j
    }

    fn id(&self) -> (usize, usize) {
        (self.source, self.target)
    }
}

/// The legal moves out of one cell, generated on the fly.
#[derive(Debug, Clone)]
pub struct Edges<'a> {
    graph: &'a GridGraph,
    from: usize,
    next_move: usize,
}

impl Iterator for Edges<'_> {
    type Item = GridEdge;

    fn next(&mut self) -> Option<GridEdge> {
        if !self.graph.passable_index(self.from) {
            return None;
        }
        while self.next_move < 8 {
            let k = self.next_move;
            self.next_move += 1;
            if let Some(m) = self.graph.step(self.from, k) {
                let energy_j = self.graph.energy_index_j(self.from, m.to, m.length_m);
                return Some(GridEdge { source: self.from, target: m.to, energy_j });
            }
        }
        None
    }
}

/// The neighbours of one cell.
#[derive(Debug, Clone)]
pub struct Neighbors<'a>(Edges<'a>);

impl Iterator for Neighbors<'_> {
    type Item = usize;

    fn next(&mut self) -> Option<usize> {
        self.0.next().map(|e| e.target)
    }
}

/// Every edge of the graph, cell by cell.
#[derive(Debug, Clone)]
pub struct EdgeReferences<'a> {
    edges: Edges<'a>,
}

impl Iterator for EdgeReferences<'_> {
    type Item = GridEdge;

    fn next(&mut self) -> Option<GridEdge> {
        loop {
            if let Some(e) = self.edges.next() {
                return Some(e);
            }
            if self.edges.from + 1 >= self.edges.graph.cell_count() {
                return None;
            }
            self.edges.from += 1;
            self.edges.next_move = 0;
        }
    }
}

impl GraphBase for GridGraph {
    type EdgeId = (usize, usize);
    type NodeId = usize;
}

impl Data for GridGraph {
    type NodeWeight = ();
    type EdgeWeight = f64;
}

impl NodeCount for GridGraph {
    fn node_count(&self) -> usize {
        self.cell_count()
    }
}

impl NodeIndexable for GridGraph {
    fn node_bound(&self) -> usize {
        self.cell_count()
    }

    fn to_index(&self, a: usize) -> usize {
        a
    }

    fn from_index(&self, i: usize) -> usize {
        i
    }
}

impl Visitable for GridGraph {
    type Map = FixedBitSet;

    fn visit_map(&self) -> FixedBitSet {
        FixedBitSet::with_capacity(self.cell_count())
    }

    fn reset_map(&self, map: &mut FixedBitSet) {
        map.clear();
        map.grow(self.cell_count());
    }
}

impl<'a> IntoEdges for &'a GridGraph {
    type Edges = Edges<'a>;

    fn edges(self, a: usize) -> Edges<'a> {
        Edges { graph: self, from: a, next_move: 0 }
    }
}

impl<'a> IntoNeighbors for &'a GridGraph {
    type Neighbors = Neighbors<'a>;

    fn neighbors(self, a: usize) -> Neighbors<'a> {
        Neighbors(self.edges(a))
    }
}

impl<'a> IntoEdgeReferences for &'a GridGraph {
    type EdgeRef = GridEdge;
    type EdgeReferences = EdgeReferences<'a>;

    fn edge_references(self) -> EdgeReferences<'a> {
        EdgeReferences { edges: self.edges(0) }
    }
}

impl IntoNodeIdentifiers for &GridGraph {
    type NodeIdentifiers = std::ops::Range<usize>;

    fn node_identifiers(self) -> std::ops::Range<usize> {
        0..self.cell_count()
    }
}
