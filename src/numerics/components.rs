//! Independent parts of a sparse structure: the connected components of a graph (union–find
//! with path halving; Tarjan 1975, J. ACM 22), the large ones kept apart and the small ones
//! gathered into one part. A conic program or a KKT system whose graph falls apart is solved
//! part by part, side by side, at the same cost per part and in a fraction of the time.
//!
//! The parts depend on the graph only, never on the number of threads, so whatever is
//! computed from them is the same bit for bit however many run.

/// A component is a part of its own when it holds at least this share of the nodes; the
/// smaller ones (e.g. one reserve actuator at one collocation point) are gathered into one
/// part, since a program or a factorisation per component would cost more in setup than it
/// saves.
const OWN_PART_SHARE: f64 = 0.1;

/// The connected components of the graph on the nodes `0..nodes` with the edges `edges`, in
/// the order of their first node, each one's nodes ascending (a node without edges is a
/// component of its own).
pub fn connected_components(
    nodes: usize,
    edges: impl IntoIterator<Item = (usize, usize)>,
) -> Vec<Vec<usize>> {
    let mut parent: Vec<usize> = (0..nodes).collect();
    let root = |parent: &mut Vec<usize>, mut i: usize| {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    };
    for (a, b) in edges {
        let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
        // The smaller index is the root: a component is named by its first node.
        parent[ra.max(rb)] = ra.min(rb);
    }
    let mut by_root: Vec<Vec<usize>> = vec![Vec::new(); nodes];
    for node in 0..nodes {
        let r = root(&mut parent, node);
        by_root[r].push(node);
    }
    by_root.into_iter().filter(|c| !c.is_empty()).collect()
}

/// The parts of the graph on the nodes `0..nodes` with the edges `edges`: every connected
/// component with at least a tenth of the nodes, in the order of its first node, then the
/// other components together; each part's nodes ascending. One part, all nodes, unless at
/// least two components are that large (one large component and a few loose nodes — a
/// variable no row names — are not worth two solves).
pub fn independent_parts(
    nodes: usize,
    edges: impl IntoIterator<Item = (usize, usize)>,
) -> Vec<Vec<usize>> {
    let (mut parts, small): (Vec<Vec<usize>>, Vec<Vec<usize>>) = connected_components(nodes, edges)
        .into_iter()
        .partition(|c| c.len() as f64 >= OWN_PART_SHARE * nodes as f64);
    if parts.len() < 2 {
        return vec![(0..nodes).collect()];
    }
    let mut rest: Vec<usize> = small.concat();
    rest.sort_unstable();
    if !rest.is_empty() {
        parts.push(rest);
    }
    parts
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Nodes 0–3 and 4–7 form two chains (interleaved edges), 8, 9, 10 are alone: the chains
    /// (4/11 each) are parts, the singles (1/11 < 1/10 each) one more; an edge between the
    /// chains joins them, and one large component with loose nodes is one part.
    #[test]
    fn large_components_are_parts_and_small_ones_are_gathered() {
        let chains = [(0, 1), (4, 5), (1, 2), (5, 6), (3, 2), (7, 6)];
        let parts = independent_parts(11, chains);
        assert_eq!(parts, [vec![0, 1, 2, 3], vec![4, 5, 6, 7], vec![8, 9, 10]]);
        let joined = independent_parts(11, chains.into_iter().chain([(3, 4)]));
        assert_eq!(joined, [(0..11).collect::<Vec<_>>()]);
        assert_eq!(independent_parts(3, []), [vec![0], vec![1], vec![2]]);
    }
}
