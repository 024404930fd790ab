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
            + self.carried_in.abs();
        self.scale = self.scale.max(s);
    }
}
