// Pressure equation of the PISO loop for the variable-density gas. The
// density rho(T) is known from the energy equation (low Mach: it does not
// depend on p), so the continuity equation (MODEL.md Eq. 5) becomes
//
//   div(phiHbyA) - div((eps rho rAU)_f grad p) = -d(eps rho)/dt
//
// and carries the change of eps rho from the voidage sent by the DEM and
// from the temperature. phi is the mass flux (eps rho U)_f . S.

volScalarField rAU(1.0/UEqn.A());
surfaceScalarField rhorAUf("rhorAUf", fvc::interpolate(epsRho*rAU));
volVectorField HbyA(constrainHbyA(rAU*UEqn.H(), U, p));

// On inlets HbyA is taken from the adjacent cell, not set to the imposed U
// as constrainHbyA does: the fixed-flux pressure gradient on the inlet then
// follows the momentum balance of that cell. In a bed that starts at the
// inlet this is the drag gradient (with HbyA = U_b it would be zero, the
// first half cell would carry no pressure drop and the first cell's
// reconstructed velocity would be far too low)
for (const label patchi : inletPatches)
{
    HbyA.boundaryFieldRef()[patchi] ==
        HbyA.boundaryField()[patchi].patchInternalField();
}

surfaceScalarField phig("phig", rhorAUf*epsRhof*(g & mesh.Sf()));

surfaceScalarField phiHbyA
(
    "phiHbyA",
    fvc::flux(epsRho*HbyA)
  + rhorAUf*fvc::ddtCorr(epsRho, U, phi)
  + phig
);

// Fixed-flux pressure on inlet and walls: the flux through them is the
// imposed one
constrainPressure(p, epsRho, U, phiHbyA, rhorAUf);

while (piso.correctNonOrthogonal())
{
    fvScalarMatrix pEqn
    (
        fvc::ddt(epsRho)
      + fvc::div(phiHbyA)
      - fvm::laplacian(rhorAUf, p)
    );

    const scalar residual =
        pEqn.solve(mesh.solver(p.select(piso.finalInnerIter())))
       .initialResidual();
    if (piso.corrPISO() == 1 && piso.corrNonOrtho() == 1)
    {
        diagnostics.residualP = residual;
    }
    diagnostics.residualPFinal = residual;

    if (piso.finalNonOrthogonalIter())
    {
        phi = phiHbyA + pEqn.flux();
        // The cell velocity with the cell pressure gradient, as pimpleFoam
        // does: reconstructing it from the pressure fluxes instead (the
        // buoyant solvers' form) fed back into HbyA and grew a lateral
        // velocity by x100 per step at the core corners of the fluidized
        // bed's O-grid. Gravity, a known force, is reconstructed from the
        // face values the flux used, so a hydrostatic state stays at rest.
        U = HbyA + rAU*(gravityForce - fvc::grad(p));
        U.correctBoundaryConditions();
    }
}
