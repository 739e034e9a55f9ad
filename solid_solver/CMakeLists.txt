# lbmlsm::solid (lattice spring model) and the solid_solver process.
