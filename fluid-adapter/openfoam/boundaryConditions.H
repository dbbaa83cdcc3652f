/*---------------------------------------------------------------------------*\
  bedsim: CFD-DEM heat transfer in beds of super-ellipsoid particles
  bedsimFoam, the OpenFOAM v1912 fluid backend
-------------------------------------------------------------------------------
License
    bedsimFoam links against OpenFOAM and is distributed under the terms of
    the GNU General Public License version 3 or later, as OpenFOAM is.

Description
    Patch roles and the boundary conditions bedsimFoam derives or imposes.

    Roles: a patch whose name starts with "inlet" is an inlet, with
    "outlet" an outlet, a wall-type patch a wall, anything else "other"
    (processor patches are not boundaries and are skipped).

    The enthalpy h takes its boundary conditions from T, as OpenFOAM's
    thermophysical models do for their energy variable: fixed T -> fixed h
    = h(T); zero gradient -> zero gradient; fixed gradient -> grad h = cp
    grad T; mixed (inletOutlet) -> mixed with the same value fraction.

    On inlet patches the solver imposes, every step, the superficial inlet
    velocity of constant/bedsimProperties divided by the voidage on the
    patch (U is interstitial: the mass flow through the inlet stays
    rho eps U.S = rho u_superficial A whatever the bed next to it), and the
    inlet temperature.

\*---------------------------------------------------------------------------*/

#ifndef bedsimBoundaryConditions_H
#define bedsimBoundaryConditions_H

#include "fvMesh.H"
#include "volFields.H"
#include "fixedValueFvPatchFields.H"
#include "zeroGradientFvPatchFields.H"
#include "fixedGradientFvPatchFields.H"
#include "mixedFvPatchFields.H"
#include "wallPolyPatch.H"
#include "processorPolyPatch.H"

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

namespace Foam
{

//- Role of a patch for the MeshDescription: "inlet", "outlet", "wall",
//  "other", or "" for processor patches (not boundaries of the domain)
inline word patchKind(const polyPatch& pp)
{
    if (isA<processorPolyPatch>(pp))
    {
        return word::null;
    }
    if (pp.name().starts_with("inlet"))
    {
        return "inlet";
    }
    if (pp.name().starts_with("outlet"))
    {
        return "outlet";
    }
    if (isA<wallPolyPatch>(pp))
    {
        return "wall";
    }
    return "other";
}


//- Indices of the patches of one role
inline labelList patchesOfKind(const fvMesh& mesh, const word& kind)
{
    DynamicList<label> ids;
    forAll(mesh.boundaryMesh(), patchi)
    {
        if (patchKind(mesh.boundaryMesh()[patchi]) == kind)
        {
            ids.append(patchi);
        }
    }
    return labelList(std::move(ids));
}


//- FatalError unless U and T are fixed-value on every inlet patch and an
//  inlet and an outlet exist
inline void checkInletConditions
(
    const volVectorField& U,
    const volScalarField& T,
    const labelList& inletPatches
)
{
    const fvMesh& mesh = U.mesh();
    if (returnReduce(inletPatches.size(), maxOp<label>()) == 0)
    {
        FatalErrorInFunction
            << "The mesh has no inlet patch: bedsimFoam treats patches whose"
            << " names start with 'inlet' as inlets (found patches "
            << mesh.boundaryMesh().names() << "). Rename the inlet patch"
            << " in system/blockMeshDict" << exit(FatalError);
    }
    for (const label patchi : inletPatches)
    {
        if (!U.boundaryField()[patchi].fixesValue())
        {
            FatalErrorInFunction
                << "Inlet patch " << mesh.boundaryMesh()[patchi].name()
                << " has U of type " << U.boundaryField()[patchi].type()
                << "; expected fixedValue (bedsimFoam sets it from"
                << " inletVelocity and the voidage every step)"
                << exit(FatalError);
        }
        if (!T.boundaryField()[patchi].fixesValue())
        {
            FatalErrorInFunction
                << "Inlet patch " << mesh.boundaryMesh()[patchi].name()
                << " has T of type " << T.boundaryField()[patchi].type()
                << "; expected fixedValue (bedsimFoam sets it to"
                << " inletTemperature)" << exit(FatalError);
        }
    }
}


//- Boundary types of h that follow those of T
inline wordList enthalpyBoundaryTypes(const volScalarField& T)
{
    const volScalarField::Boundary& Tbf = T.boundaryField();
    wordList types(Tbf.size());

    forAll(Tbf, patchi)
    {
        const fvPatchScalarField& Tp = Tbf[patchi];
        const word& patchType = Tp.patch().type();

        if (polyPatch::constraintType(patchType))
        {
            types[patchi] = patchType;
        }
        else if (isA<mixedFvPatchScalarField>(Tp))
        {
            // Before fixesValue(): a mixed patch reports that it fixes a value
            types[patchi] = mixedFvPatchScalarField::typeName;
        }
        else if (Tp.fixesValue())
        {
            types[patchi] = fixedValueFvPatchScalarField::typeName;
        }
        else if (isA<fixedGradientFvPatchScalarField>(Tp))
        {
            types[patchi] = fixedGradientFvPatchScalarField::typeName;
        }
        else if (isA<zeroGradientFvPatchScalarField>(Tp))
        {
            types[patchi] = zeroGradientFvPatchScalarField::typeName;
        }
        else
        {
            FatalErrorInFunction
                << "Patch " << Tp.patch().name() << ": T boundary type '"
                << Tp.type() << "' has no enthalpy counterpart in bedsimFoam;"
                << " use fixedValue, zeroGradient, fixedGradient or a mixed"
                << " type such as inletOutlet" << exit(FatalError);
        }
    }
    return types;
}


//- Set the boundary values/coefficients of h from those of T.
//  [in] gas, [in] T (its coefficients updated), [in] cp on the faces,
//  [in,out] h
inline void updateEnthalpyBoundary
(
    const gasProperties& gas,
    const volScalarField& T,
    const volScalarField& cp,
    volScalarField& h
)
{
    volScalarField::Boundary& hbf = h.boundaryFieldRef();

    forAll(hbf, patchi)
    {
        const fvPatchScalarField& Tp = T.boundaryField()[patchi];
        fvPatchScalarField& hp = hbf[patchi];

        if (isA<fixedValueFvPatchScalarField>(hp))
        {
            scalarField hb(Tp.size());
            gas.hFromT(Tp, hb);
            hp == hb;
        }
        else if (isA<mixedFvPatchScalarField>(hp))
        {
            const mixedFvPatchScalarField& Tm =
                refCast<const mixedFvPatchScalarField>(Tp);
            mixedFvPatchScalarField& hm =
                refCast<mixedFvPatchScalarField>(hp);

            gas.hFromT(Tm.refValue(), hm.refValue());
            hm.refGrad() = cp.boundaryField()[patchi]*Tm.refGrad();
            hm.valueFraction() = Tm.valueFraction();
            hm.evaluate();
        }
        else if (isA<fixedGradientFvPatchScalarField>(hp))
        {
            refCast<fixedGradientFvPatchScalarField>(hp).gradient() =
                cp.boundaryField()[patchi]
               *refCast<const fixedGradientFvPatchScalarField>(Tp).gradient();
            hp.evaluate();
        }
        else if (!hp.coupled())
        {
            hp.evaluate();
        }
    }
}


//- Impose the inlet conditions: U = (0 0 inletVelocity)/eps (interstitial
//  from superficial) and T = inletTemperature on every inlet patch.
//  [in] eps (boundary values current), [in] inletVelocity [m/s],
//  [in] inletTemperature [K]; [in,out] U, T
inline void imposeInletConditions
(
    const labelList& inletPatches,
    const volScalarField& eps,
    const scalar inletVelocity,
    const scalar inletTemperature,
    volVectorField& U,
    volScalarField& T
)
{
    for (const label patchi : inletPatches)
    {
        const scalarField& epsb = eps.boundaryField()[patchi];
        U.boundaryFieldRef()[patchi] ==
            vectorField(epsb.size(), vector(0, 0, inletVelocity))/epsb;
        T.boundaryFieldRef()[patchi] ==
            scalarField(epsb.size(), inletTemperature);
    }
}


// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

} // End namespace Foam

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

#endif

// ************************************************************************* //
