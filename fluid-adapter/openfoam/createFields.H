// bedsimFoam: the case settings, the gas fields and the exchange fields.
// Every state field is AUTO_WRITE so that OUTPUT writes it for ParaView and
// CHECKPOINT (with its old-time levels and the Crank-Nicolson ddt0 fields
// that OpenFOAM registers) holds everything a bit-identical resume needs.

Info<< "Reading constant/bedsimProperties\n" << endl;

IOdictionary bedsimProperties
(
    IOobject
    (
        "bedsimProperties",
        runTime.constant(),
        mesh,
        IOobject::MUST_READ,
        IOobject::NO_WRITE
    )
);

const gasProperties gas(bedsimProperties);

//- Superficial inlet velocity along +z [m/s]
const scalar inletVelocity(bedsimProperties.get<scalar>("inletVelocity"));

//- Inlet gas temperature [K]
const scalar inletTemperature(bedsimProperties.get<scalar>("inletTemperature"));

//- Gravity [m/s^2]: the one source for the gas and the MeshDescription
const dimensionedVector g
(
    "g",
    dimAcceleration,
    bedsimProperties.get<vector>("gravity")
);

//- Requested lattice spacing [m]; <= 0 selects the default
const scalar latticeSpacing
(
    bedsimProperties.getOrDefault<scalar>("latticeSpacing", -1)
);

//- While the voidage holds from step to step (a frozen bed), the flow
//  (momentum and pressure) is solved every flowInterval coupling steps and
//  only the energy equation between them (docs/fluid-openfoam.md)
const label flowInterval
(
    bedsimProperties.getOrDefault<label>("flowInterval", 1)
);
if (flowInterval < 1)
{
    FatalErrorInFunction
        << "flowInterval " << flowInterval << " in constant/bedsimProperties:"
        << " expected 1 or more coupling steps" << exit(FatalError);
}

//- How long to wait for the hub's Hello and the DEM's Ack [s]
const scalar handshakeTimeout
(
    bedsimProperties.getOrDefault<scalar>("handshakeTimeout", 60)
);

//- How long to wait for the next message between steps [s]
const scalar stepTimeout
(
    bedsimProperties.getOrDefault<scalar>("stepTimeout", 3600)
);

Info<< "Reading field p (gauge pressure)\n" << endl;
volScalarField p
(
    IOobject
    (
        "p",
        runTime.timeName(),
        mesh,
        IOobject::MUST_READ,
        IOobject::AUTO_WRITE
    ),
    mesh
);

Info<< "Reading field U (interstitial gas velocity)\n" << endl;
volVectorField U
(
    IOobject
    (
        "U",
        runTime.timeName(),
        mesh,
        IOobject::MUST_READ,
        IOobject::AUTO_WRITE
    ),
    mesh
);

Info<< "Reading field T (gas temperature)\n" << endl;
volScalarField T
(
    IOobject
    (
        "T",
        runTime.timeName(),
        mesh,
        IOobject::MUST_READ,
        IOobject::AUTO_WRITE
    ),
    mesh
);

//- Voidage from the DEM (Eq. 7); 1 until the first ParticleToFluid
volScalarField eps
(
    IOobject
    (
        "eps",
        runTime.timeName(),
        mesh,
        IOobject::READ_IF_PRESENT,
        IOobject::AUTO_WRITE
    ),
    mesh,
    dimensionedScalar("one", dimless, 1.0),
    zeroGradientFvPatchScalarField::typeName
);

// Gas properties from T (gasProperties.H): calculated on every face too
volScalarField rho
(
    IOobject("rho", runTime.timeName(), mesh, IOobject::NO_READ, IOobject::AUTO_WRITE),
    mesh,
    dimensionedScalar(dimDensity, Zero),
    calculatedFvPatchScalarField::typeName
);
volScalarField mu
(
    IOobject("mu", runTime.timeName(), mesh, IOobject::NO_READ, IOobject::AUTO_WRITE),
    mesh,
    dimensionedScalar(dimDynamicViscosity, Zero),
    calculatedFvPatchScalarField::typeName
);
volScalarField kappa
(
    IOobject("kappa", runTime.timeName(), mesh, IOobject::NO_READ, IOobject::AUTO_WRITE),
    mesh,
    dimensionedScalar(dimPower/dimLength/dimTemperature, Zero),
    calculatedFvPatchScalarField::typeName
);
volScalarField cp
(
    IOobject("cp", runTime.timeName(), mesh, IOobject::NO_READ, IOobject::AUTO_WRITE),
    mesh,
    dimensionedScalar(dimSpecificHeatCapacity, Zero),
    calculatedFvPatchScalarField::typeName
);
gas.correct(T, rho, mu, kappa, cp);

//- Sensible enthalpy h = int_Tref^T cp dT, the transported energy variable
volScalarField h
(
    IOobject
    (
        "h",
        runTime.timeName(),
        mesh,
        IOobject::READ_IF_PRESENT,
        IOobject::AUTO_WRITE
    ),
    mesh,
    dimensionedScalar(dimEnergy/dimMass, Zero),
    enthalpyBoundaryTypes(T)
);
if (!h.headerOk())
{
    gas.hFromT(T.primitiveField(), h.primitiveFieldRef());
}
updateEnthalpyBoundary(gas, T, cp, h);

//- eps rho: the density of the continuity equation (Eq. 5)
volScalarField epsRho
(
    IOobject
    (
        "epsRho",
        runTime.timeName(),
        mesh,
        IOobject::READ_IF_PRESENT,
        IOobject::AUTO_WRITE
    ),
    eps*rho
);

Info<< "Reading/calculating the mass flux phi = (eps rho U)_f . S\n" << endl;
surfaceScalarField phi
(
    IOobject
    (
        "phi",
        runTime.timeName(),
        mesh,
        IOobject::READ_IF_PRESENT,
        IOobject::AUTO_WRITE
    ),
    fvc::flux(epsRho*U)
);

// Exchange fields of the ParticleToFluid (proto/coupling.proto):
// f = -Kd U + KdU + Fexp (N/m^3), q = QcT - Qc T (W/m^3)
volScalarField Kd
(
    IOobject("dragCoefficient", runTime.timeName(), mesh, IOobject::READ_IF_PRESENT, IOobject::AUTO_WRITE),
    mesh,
    dimensionedScalar(dimDensity/dimTime, Zero),
    zeroGradientFvPatchScalarField::typeName
);
volVectorField KdU
(
    IOobject("dragCoefficientVelocity", runTime.timeName(), mesh, IOobject::READ_IF_PRESENT, IOobject::AUTO_WRITE),
    mesh,
    dimensionedVector(dimForce/dimVolume, Zero),
    zeroGradientFvPatchVectorField::typeName
);
volVectorField Fexp
(
    IOobject("explicitForce", runTime.timeName(), mesh, IOobject::READ_IF_PRESENT, IOobject::AUTO_WRITE),
    mesh,
    dimensionedVector(dimForce/dimVolume, Zero),
    zeroGradientFvPatchVectorField::typeName
);
volScalarField Qc
(
    IOobject("heatCoefficient", runTime.timeName(), mesh, IOobject::READ_IF_PRESENT, IOobject::AUTO_WRITE),
    mesh,
    dimensionedScalar(dimPower/dimVolume/dimTemperature, Zero),
    zeroGradientFvPatchScalarField::typeName
);
volScalarField QcT
(
    IOobject("heatCoefficientTemperature", runTime.timeName(), mesh, IOobject::READ_IF_PRESENT, IOobject::AUTO_WRITE),
    mesh,
    dimensionedScalar(dimPower/dimVolume, Zero),
    zeroGradientFvPatchScalarField::typeName
);

// The time derivatives need the value at the start of each step: make the
// old-time levels exist from the start (an old time created later would be
// a copy of an already updated field)
U.oldTime();
h.oldTime();
epsRho.oldTime();
phi.oldTime();

mesh.setFluxRequired(p.name());

// Patch roles for the boundary conditions the solver imposes and for the
// MeshDescription (names starting "inlet"/"outlet", wall-type patches)
const labelList inletPatches(patchesOfKind(mesh, "inlet"));
const labelList outletPatches(patchesOfKind(mesh, "outlet"));
checkInletConditions(U, T, inletPatches);
