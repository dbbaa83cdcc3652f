// Continuity (MODEL.md Eq. 5) solved for eps rho with the mass flux of the
// last step, as OpenFOAM's rhoPimpleFoam and buoyantPimpleFoam solve rhoEqn
// at the start of a time step: the energy equation then transports h with
// a density that satisfies continuity with its flux, which keeps the flux
// form bounded. The equation of state (EEqn.H) and the pressure equation
// (pEqn.H) bring in the new voidage and temperature.
{
    fvScalarMatrix epsRhoEqn
    (
        fvm::ddt(epsRho)
      + fvc::div(phi)
    );

    epsRhoEqn.solve();
}
