// Momentum equation, "model B" (MODEL.md Eq. 6 and section 5):
//
//   d(eps rho U)/dt + div(phi U) - div(eps tau) = -grad p + eps rho g + F_s
//   F_s = -Kd U + KdU + Fexp,   tau = mu (grad U + grad U^T - 2/3 div U I)
//
// The drag coefficient Kd is implicit (fvm::Sp), the rest explicit, as the
// semi-implicit exchange of proto/coupling.proto intends. Gravity enters
// the pressure equation as a face flux (pEqn.H), as in OpenFOAM's buoyant
// and DPM solvers, so that a hydrostatic balance is kept exactly at faces.

const volScalarField epsMu("epsMu", eps*mu);
const surfaceScalarField epsRhof("epsRhof", fvc::interpolate(epsRho));

fvVectorMatrix UEqn
(
    fvm::ddt(epsRho, U)
  + fvm::div(phi, U)
  - fvm::laplacian(epsMu, U)
  - fvc::div(epsMu*dev2(fvc::grad(U)().T()))
 ==
    KdU + Fexp
  - fvm::Sp(Kd, U)
);

UEqn.relax();

// eps rho g per cell, from the face values the pressure equation uses
const volVectorField gravityForce
(
    "gravityForce",
    fvc::reconstruct(epsRhof*(g & mesh.Sf()))
);

if (piso.momentumPredictor())
{
    diagnostics.residualU = cmptMax
    (
        solve(UEqn == gravityForce - fvc::grad(p)).initialResidual()
    );
}
