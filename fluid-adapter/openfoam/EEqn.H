// Energy equation (MODEL.md Eq. 8) in conservative form for the sensible
// enthalpy h = int_Tref^T cp dT:
//
//   d(eps rho h)/dt + div(phi h) - div(eps kappa/cp grad h) = QcT - Qc T
//
// With the continuity equation this is eps rho cp (dT/dt + U.grad T) =
// div(eps kappa grad T) + q, Eq. 8; in flux form the discrete enthalpy
// balance holds to solver tolerance (what enters minus what leaves equals
// what the particles give). The heat source q = QcT - Qc T (semi-implicit,
// proto/coupling.proto) is linearised about the current state,
// T ~ T* + (h - h*)/cp*, so Qc/cp goes into the matrix diagonal. The
// conduction flux is written in h with kappa/cp, as OpenFOAM's
// thermophysical solvers do (alphaEff); pressure work and viscous heating
// are negligible at low Mach number. eps rho here is the one the
// continuity equation gives with the mass flux of the last step
// (epsRhoEqn.H), so the flux form is also bounded; the density of the new
// voidage and temperature follows from the equation of state after it.
{
    T.boundaryFieldRef().updateCoeffs();
    updateEnthalpyBoundary(gas, T, cp, h);

    const volScalarField epsAlpha("epsAlpha", eps*kappa/cp);
    const volScalarField QcByCp("QcByCp", Qc/cp);

    fvScalarMatrix EEqn
    (
        fvm::ddt(epsRho, h)
      + fvm::div(phi, h)
      - fvm::laplacian(epsAlpha, h)
     ==
        QcT - Qc*T + QcByCp*h
      - fvm::Sp(QcByCp, h)
    );

    EEqn.relax();

    diagnostics.residualH = EEqn.solve().initialResidual();

    gas.TFromH(h.primitiveField(), T.primitiveFieldRef());
    T.correctBoundaryConditions();

    gas.correct(T, rho, mu, kappa, cp);
    epsRho = eps*rho;
}
