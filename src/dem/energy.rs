//! Energy bookkeeping and the instability guard. Every step the engine knows the kinetic and
//! gravitational energy of the dynamic bodies, the elastic energy in bonds and contacts, what
//! bonds and contacts have dissipated, and the work put in by kinematic bodies and moving walls.
//! Their balance drifts only by integration error; a gain beyond the tolerance with no work
//! put in means the step is unstable.

/// Energies of the system, J. `potential` is gravitational, relative to the start.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EnergyLedger {
    /// Kinetic energy of dynamic bodies (translation + rotation), J.
    pub kinetic: f64,
    /// Gravitational potential energy relative to the first evaluation, J.
    pub potential: f64,
    /// Elastic energy in bond nodes, J.
    pub bond_elastic: f64,
    /// Elastic energy in contact springs, J.
    pub contact_elastic: f64,
    /// Energy dissipated by bond laws so far, J.
    pub bond_dissipated: f64,
    /// Energy dissipated by contact dashpots and friction so far, J.
    pub contact_dissipated: f64,
    /// Energy dissipated by the bond dashpots (internal damping) so far, J.
    pub damping_dissipated: f64,
    /// Work done on the system by kinematic bodies and moving walls so far, J.
    pub external_work: f64,
    /// Kinetic and gravitational energy brought in by bodies added after the start (feed)
    /// minus that taken out by bodies removed (discharge), J. The elastic energy still held
    /// by a removed body's broken faces and contacts leaves unbooked (a small loss; the guard
    /// looks only for gains).
    pub carried_in: f64,
    /// Elastic energy that swapping bodies for cells added (negative: removed), J: a whole
    /// rock for its bonded cells, a crumbling cell for its sub-cells (see [`super::swap`]).
    #[serde(default)]
    pub swapped: f64,
    /// Largest energy scale seen (for the relative guard), J.
    pub scale: f64,
    /// The balance at the first evaluation, J.
    pub initial: f64,
}

impl EnergyLedger {
    /// Everything the system holds or has lost, minus what was put in, J. Constant in exact
    /// arithmetic.
    pub fn balance(&self) -> f64 {
        self.kinetic + self.potential + self.bond_elastic + self.contact_elastic + self.dissipated()
            - self.external_work
            - self.carried_in
            - self.swapped
    }

    /// Everything dissipated so far (bond laws, contacts, bond dashpots), J.
    pub fn dissipated(&self) -> f64 {
        self.bond_dissipated + self.contact_dissipated + self.damping_dissipated
    }

    /// Energy gained since the start with no work put in, J (negative: lost).
    pub fn gain(&self) -> f64 {
        self.balance() - self.initial
    }

    /// Update the running scale of the run from the present energies.
    pub fn update_scale(&mut self) {
        let s = self.kinetic
            + self.potential.abs()
            + self.bond_elastic
            + self.contact_elastic
            + self.dissipated()
            + self.external_work.abs()
            + self.carried_in.abs()
            + self.swapped.abs();
        self.scale = self.scale.max(s);
    }
}

/// The fracture energy the bond laws owed, against what they spent, on the nodes they broke,
/// J (CPU engine; the device does not keep it). For each node its law broke (a node torn by
/// the slide limit and one too coarse for its law are left out), `owed_j` adds G_c of the
/// node's onset mix ([`crate::dem::bondlaw::BondLaw::fracture_energy`]) × the node's area
/// and `spent_j` what the law dissipated on the node. spent / owed is 1 for a law that keeps
/// its energy at any cell size, whatever the mix of the crack's faces; the viscoplastic law
/// spends more by its viscous work.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FractureAccount {
    /// Σ G_c(onset mix) × node area over the nodes the law broke, J.
    pub owed_j: f64,
    /// Σ what the law dissipated × node area over the same nodes, J.
    pub spent_j: f64,
    /// How many nodes are counted.
    pub nodes: u64,
}

impl FractureAccount {
    /// Add another account's sums.
    pub fn add(&mut self, o: &FractureAccount) {
        self.owed_j += o.owed_j;
        self.spent_j += o.spent_j;
        self.nodes += o.nodes;
    }

    /// spent / owed (NaN when no node is counted).
    pub fn ratio(&self) -> f64 {
        if self.owed_j > 0.0 {
            self.spent_j / self.owed_j
        } else {
            f64::NAN
        }
    }
}
