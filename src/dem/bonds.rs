//! Nodal bonds (Fig. 5, eqs 6–9) as flat arrays. A face bond joins two cells across their
//! shared face; it has one node per vertex of that face, each carrying the area A/n, with the
//! reference length l = l_i + l_j. What all nodes of a face share (bodies, normals, length,
//! area share, strengths) is stored once per face; a node holds only its two anchors, its face
//! and its history. A face is intact while any of its nodes is; the two cells do not touch by
//! contact until every node has failed and the crack has opened.

use crate::geom::V3;

/// History of one bond node, updated by its bond law. The meaning of `kappa` and `aux` is the
/// law's own while the node is intact (for the damage laws, kappa is the largest effective
/// opening reached past onset, m); once it is broken, `aux` holds the crack-closure slip (see
/// [`super::closure`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NodeState {
    /// Damage D ∈ [0, 1] (1 = no traction left).
    pub damage: f64,
    /// Largest effective opening reached past onset, m (or the law's own history variable).
    pub kappa: f64,
    /// History slots for laws that need them (displacement jump α, softening β, …); after
    /// failure, the closure slip in body i's frame, m.
    pub aux: [f64; 3],
    /// Energy dissipated so far per unit bond area, J/m².
    pub dissipated: f64,
    /// The node carries no cohesive traction any more and never will.
    pub broken: bool,
    /// The law could not dissipate its fracture energy because the cell is too coarse
    /// (snap-back); it failed like a brittle bond.
    pub coarse: bool,
}

/// All bond nodes and faces (struct of arrays).
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Bonds {
    /// Node position relative to body i's centroid, in i's body frame, m.
    pub anchor_i: Vec<V3>,
    /// Node position relative to body j's centroid, in j's body frame, m.
    pub anchor_j: Vec<V3>,
    /// Face index of each node.
    pub face: Vec<u32>,
    /// Law history of each node.
    pub state: Vec<NodeState>,
    /// The node has never been loaded past its onset criterion: it is linear elastic and its
    /// `state` is still the default (a compact flag, so intact rock never reads the state).
    pub virgin: Vec<bool>,
    /// For each face: the two bodies (i, j).
    pub face_bodies: Vec<(u32, u32)>,
    /// For each face: outward normal of body i, in i's body frame.
    pub face_normal_i: Vec<V3>,
    /// For each face: outward normal of body j, in j's body frame.
    pub face_normal_j: Vec<V3>,
    /// For each face: reference length l = l_i + l_j, m.
    pub face_length: Vec<f64>,
    /// For each face: area carried by each of its nodes, A/n, m².
    pub face_node_area: Vec<f64>,
    /// For each face: tensile strength of its nodes, Pa.
    pub face_strength_n: Vec<f64>,
    /// For each face: shear strength of its nodes, Pa.
    pub face_strength_t: Vec<f64>,
    /// For each face: the range (first, count) of its nodes.
    pub face_nodes: Vec<(u32, u32)>,
    /// For each face: nodes not yet broken.
    pub face_intact: Vec<u32>,
    /// For each face: its area A, m².
    pub face_area: Vec<f64>,
    /// For each face: every node has failed and the crack has opened or slid, so contact (not
    /// crack closure) now acts between the two cells.
    pub face_contact: Vec<bool>,
    /// For each face: torn, for good. A node of it opened or slid past a quarter of the
    /// face's size (or the face's halves turned apart): the small-displacement kinematics of
    /// its nodes mean nothing any more, so none of them carries anything again, and contact
    /// takes over.
    #[serde(default)]
    pub face_torn: Vec<bool>,
}

/// The data needed to add one face bond.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct FaceBond {
    /// First body.
    pub i: u32,
    /// Second body.
    pub j: u32,
    /// Face area, m².
    pub area: f64,
    /// Reference length l_i + l_j, m.
    pub length: f64,
    /// Face normal in i's body frame.
    pub normal_i: V3,
    /// Face normal in j's body frame.
    pub normal_j: V3,
    /// (anchor in i's frame, anchor in j's frame) per node, m.
    pub nodes: Vec<(V3, V3)>,
    /// Tensile strength, Pa.
    pub strength_n: f64,
    /// Shear strength, Pa.
    pub strength_t: f64,
}

impl Bonds {
    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.state.len()
    }

    /// True when there are no nodes.
    pub fn is_empty(&self) -> bool {
        self.state.is_empty()
    }

    /// Number of faces.
    pub fn face_count(&self) -> usize {
        self.face_bodies.len()
    }

    /// Per body, its faces as CSR lists: `start[b]..start[b + 1]` index `list`, whose entries
    /// are `face << 1 | side` (side 1: the body is the face's j), in face order. Both
    /// backends gather the face forces through these lists, so no sum needs atomics.
    pub fn incidence(&self, n_bodies: usize) -> (Vec<u32>, Vec<u32>) {
        let mut start = vec![0u32; n_bodies + 1];
        for &(i, j) in &self.face_bodies {
            start[i as usize + 1] += 1;
            start[j as usize + 1] += 1;
        }
        for b in 0..n_bodies {
            start[b + 1] += start[b];
        }
        let mut fill = start.clone();
        let mut list = vec![0u32; start[n_bodies] as usize];
        for (f, &(i, j)) in self.face_bodies.iter().enumerate() {
            list[fill[i as usize] as usize] = (f as u32) << 1;
            fill[i as usize] += 1;
            list[fill[j as usize] as usize] = ((f as u32) << 1) | 1;
            fill[j as usize] += 1;
        }
        (start, list)
    }

    /// The two bodies of node `k`.
    pub fn node_bodies(&self, k: usize) -> (usize, usize) {
        let (i, j) = self.face_bodies[self.face[k] as usize];
        (i as usize, j as usize)
    }

    /// Add a face bond; its area is split evenly over its nodes.
    pub fn add_face(&mut self, f: &FaceBond) {
        let face = self.face_bodies.len() as u32;
        let start = self.len() as u32;
        for (ai, aj) in &f.nodes {
            self.anchor_i.push(*ai);
            self.anchor_j.push(*aj);
            self.state.push(NodeState::default());
            self.virgin.push(true);
            self.face.push(face);
        }
        self.face_bodies.push((f.i, f.j));
        self.face_normal_i.push(f.normal_i);
        self.face_normal_j.push(f.normal_j);
        self.face_length.push(f.length);
        self.face_node_area
            .push(f.area / f.nodes.len().max(1) as f64);
        self.face_strength_n.push(f.strength_n);
        self.face_strength_t.push(f.strength_t);
        self.face_nodes.push((start, f.nodes.len() as u32));
        self.face_intact.push(f.nodes.len() as u32);
        self.face_area.push(f.area);
        self.face_contact.push(false);
        self.face_torn.push(false);
    }

    /// Keep the faces whose two bodies both survive a removal, renumbering their bodies by
    /// `body_map` (new index per old body, `u32::MAX` for a removed one). Nodes go with their
    /// faces; the order of what is kept does not change.
    pub fn retain_bodies(&mut self, body_map: &[u32]) {
        let old = std::mem::take(self);
        for f in 0..old.face_count() {
            let (i, j) = old.face_bodies[f];
            let (ni, nj) = (body_map[i as usize], body_map[j as usize]);
            if ni == u32::MAX || nj == u32::MAX {
                continue;
            }
            let face = self.face_bodies.len() as u32;
            let (start, count) = old.face_nodes[f];
            let new_start = self.len() as u32;
            for k in start as usize..(start + count) as usize {
                self.anchor_i.push(old.anchor_i[k]);
                self.anchor_j.push(old.anchor_j[k]);
                self.face.push(face);
                self.state.push(old.state[k]);
                self.virgin.push(old.virgin[k]);
            }
            self.face_bodies.push((ni, nj));
            self.face_normal_i.push(old.face_normal_i[f]);
            self.face_normal_j.push(old.face_normal_j[f]);
            self.face_length.push(old.face_length[f]);
            self.face_node_area.push(old.face_node_area[f]);
            self.face_strength_n.push(old.face_strength_n[f]);
            self.face_strength_t.push(old.face_strength_t[f]);
            self.face_nodes.push((new_start, count));
            self.face_intact.push(old.face_intact[f]);
            self.face_area.push(old.face_area[f]);
            self.face_contact.push(old.face_contact[f]);
            self.face_torn
                .push(old.face_torn.get(f).copied().unwrap_or(false));
        }
    }

    /// Faces still intact (at least one node unbroken).
    pub fn intact_faces(&self) -> usize {
        self.face_intact.iter().filter(|&&c| c > 0).count()
    }

    /// Nodes broken so far.
    pub fn broken_nodes(&self) -> usize {
        self.state.iter().filter(|s| s.broken).count()
    }

    /// Mean damage of the nodes touching each body (0 for a body with no nodes).
    pub fn damage_per_body(&self, n_bodies: usize) -> Vec<f64> {
        let mut sum = vec![0.0; n_bodies];
        let mut cnt = vec![0u32; n_bodies];
        for k in 0..self.len() {
            let d = if self.state[k].broken {
                1.0
            } else {
                self.state[k].damage
            };
            let (i, j) = self.node_bodies(k);
            for b in [i, j] {
                sum[b] += d;
                cnt[b] += 1;
            }
        }
        sum.iter()
            .zip(&cnt)
            .map(|(s, &c)| if c > 0 { s / c as f64 } else { 0.0 })
            .collect()
    }
}
