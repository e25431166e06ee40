"""Spanning forests and sums along their paths, vectorised.

A forest is given by ``parent`` (n,) int64 with -1 at roots and ``parent_edge``
(n,) int64, the id of the graph edge joining a node to its parent (-1 at roots).
"""

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order, connected_components, minimum_spanning_tree


def distance_to_end(nxt):
    """Follow ``nxt`` pointers to the end of every chain (pointer jumping).

    Parameters
    ----------
    nxt : (n,) int64
        Successor of every node, -1 at the end of a chain. Chains must not cycle.

    Returns
    -------
    distance : (n,) int64
        Number of steps from every node to the end of its chain.
    end : (n,) int64
        The node at the end of every chain.
    """
    n = nxt.size
    distance = (nxt >= 0).astype(np.int64)
    end = np.where(nxt >= 0, nxt, np.arange(n))
    jump = nxt.copy()
    while True:
        v = np.flatnonzero(jump >= 0)
        if v.size == 0:
            return distance, end
        j = jump[v]
        distance[v] += distance[j]
        end[v] = end[j]
        jump[v] = jump[j]


def sum_to_root(parent, increment):
    """Sum of ``increment`` over every node's path to its root, root excluded.

    parent : (n,) int64, -1 at roots.
    increment : (n,) float64 or int64, the value of the step from a node to its parent.
    Returns (n,) array of the same dtype; 0 at roots.
    """
    total = np.where(parent >= 0, increment, 0)
    jump = parent.copy()
    while True:
        v = np.flatnonzero(jump >= 0)
        if v.size == 0:
            return total
        j = jump[v]
        total[v] += total[j]
        jump[v] = jump[j]


def spanning_forest(n_nodes, edges, roots=None, preferred=None):
    """Breadth-first spanning forest of an undirected graph, one tree per component.

    Parameters
    ----------
    n_nodes : int
    edges : (m, 2) int64
        Graph edges; their row ids are what ``parent_edge`` refers to.
    roots : (k,) int64, optional
        Preferred roots; a component without one is rooted at its smallest node.
    preferred : (m,) bool, optional
        Edges to take into the forest wherever they close no cycle (a minimum spanning
        forest with these edges cheaper); the forest is then searched breadth-first.

    Returns
    -------
    parent : (n_nodes,) int64, -1 at roots.
    parent_edge : (n_nodes,) int64, row of ``edges`` joining a node to its parent, -1 at roots.
    """
    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    if preferred is not None and np.any(preferred):
        chosen = np.flatnonzero(minimum_spanning_forest(n_nodes, edges, np.where(preferred, 1.0, 2.0)))
        parent, parent_edge = spanning_forest(n_nodes, edges[chosen], roots)
        parent_edge[parent_edge >= 0] = chosen[parent_edge[parent_edge >= 0]]
        return parent, parent_edge
    graph = sp.coo_matrix(
        (np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n_nodes, n_nodes)
    ).tocsr()
    n_comp, label = connected_components(graph, directed=False)
    chosen = np.full(n_comp, -1, dtype=np.int64)
    if roots is not None and len(roots):
        roots = np.asarray(roots, dtype=np.int64)
        chosen[label[roots[::-1]]] = roots[::-1]
    first = np.full(n_comp, n_nodes, dtype=np.int64)
    np.minimum.at(first, label, np.arange(n_nodes))
    chosen = np.where(chosen >= 0, chosen, first)
    # One breadth-first search from a virtual node tied to every component's root.
    hub = n_nodes
    rows = np.r_[edges[:, 0], np.full(n_comp, hub)]
    cols = np.r_[edges[:, 1], chosen]
    full = sp.coo_matrix((np.ones(rows.size), (rows, cols)), shape=(n_nodes + 1,) * 2).tocsr()
    _, pred = breadth_first_order(full, hub, directed=False, return_predecessors=True)
    parent = pred[:n_nodes].astype(np.int64)
    parent[parent == hub] = -1
    parent[parent < 0] = -1
    parent_edge = np.full(n_nodes, -1, dtype=np.int64)
    child = np.flatnonzero(parent >= 0)
    parent_edge[child] = edge_ids(edges, child, parent[child], n_nodes)
    return parent, parent_edge


def minimum_spanning_forest(n_nodes, edges, weight):
    """Edges of a minimum spanning forest of an undirected graph.

    Parameters
    ----------
    n_nodes : int
    edges : (m, 2) int64
    weight : (m,) float64, positive. Of edges joining the same two nodes only the
        lightest (the first of equals) can be chosen.

    Returns
    -------
    (m,) bool: whether each edge is in the forest.
    """
    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    weight = np.asarray(weight, dtype=np.float64)
    lo, hi = np.minimum(edges[:, 0], edges[:, 1]), np.maximum(edges[:, 0], edges[:, 1])
    order = np.lexsort((np.arange(len(edges)), weight, hi, lo))
    key = lo[order] * n_nodes + hi[order]
    first = np.r_[True, key[1:] != key[:-1]] & (lo[order] != hi[order])
    ids = order[first]
    tree = minimum_spanning_tree(
        sp.csr_matrix((weight[ids], (lo[ids], hi[ids])), shape=(n_nodes, n_nodes))
    ).tocoo()
    picked = np.searchsorted(key[first], tree.row.astype(np.int64) * n_nodes + tree.col)
    chosen = np.zeros(len(edges), dtype=bool)
    chosen[ids[picked]] = True
    return chosen


def edge_ids(edges, u, v, n_nodes):
    """Row of ``edges`` joining u[i] and v[i] (either direction); the first one if repeated."""
    key = np.minimum(edges[:, 0], edges[:, 1]) * n_nodes + np.maximum(edges[:, 0], edges[:, 1])
    order = np.argsort(key, kind="stable")
    query = np.minimum(u, v) * n_nodes + np.maximum(u, v)
    return order[np.searchsorted(key[order], query)]


def tree_path(parent, parent_edge, a, b):
    """Edges of the tree path from node a to node b, in order.

    Returns ``(edge_ids, from_nodes)``: each step crosses ``edge_ids[i]`` leaving
    ``from_nodes[i]``. Walks the tree in Python: use it for a handful of paths.
    """
    up_a, nodes_a = [], [a]
    up_b, nodes_b = [], [b]
    depth = {}
    x = a
    while x >= 0:
        depth[x] = len(nodes_a) - 1
        if parent[x] < 0:
            break
        up_a.append(parent_edge[x])
        x = parent[x]
        nodes_a.append(x)
    x = b
    while x not in depth:
        up_b.append(parent_edge[x])
        x = parent[x]
        nodes_b.append(x)
    lca_depth = depth[x]
    edges = up_a[:lca_depth] + up_b[::-1]
    from_nodes = nodes_a[:lca_depth] + nodes_b[1:][::-1]
    return np.asarray(edges, dtype=np.int64), np.asarray(from_nodes, dtype=np.int64)
