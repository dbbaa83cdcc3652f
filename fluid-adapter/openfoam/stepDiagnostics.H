/*---------------------------------------------------------------------------*\
  bedsim: CFD-DEM heat transfer in beds of super-ellipsoid particles
  bedsimFoam, the OpenFOAM v1912 fluid backend
-------------------------------------------------------------------------------
License
    bedsimFoam links against OpenFOAM and is distributed under the terms of
    the GNU General Public License version 3 or later, as OpenFOAM is.

Class
    Foam::stepDiagnostics

Description
    The scalars bedsimFoam reports with every FluidToParticle (its
    diagnostics map), global over all ranks, SI units:

        dp_inlet_outlet       area-mean p on the inlets minus on the outlets
                              [Pa] (includes the hydrostatic part)
        mass_flow_in/_out     mass flow through inlets / outlets [kg/s]
        H_in, H_out           enthalpy flow sum(phi h) through inlets /
                              outlets [W], h = int_298.15K^T cp dT
        T_in, T_out           mass-flow-weighted mean T on inlets/outlets [K]
        Q_particles           heat the gas takes up from the particles,
                              sum (QcT - Qc T) V [W]
        Q_conduction          conduction into the gas through all patches
                              [W] (at the inlet, mostly)
        continuity_error      dt <|d(eps rho)/dt + div phi|> / <eps rho>
                              (volume averages), as OpenFOAM's
                              continuityErrs
        courant_max           largest cell Courant number
        residual_U, residual_h, residual_p, residual_p_final
                              initial residuals of the step (p: first and
                              last PISO corrector)

    At steady state H_out - H_in = Q_particles + Q_conduction to solver
    tolerance (the energy equation is in flux form, EEqn.H).

SourceFiles
    stepDiagnostics.H (header only: bedsimFoam is a single translation unit)

\*---------------------------------------------------------------------------*/

#ifndef stepDiagnostics_H
#define stepDiagnostics_H

#include "fvCFD.H"

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

namespace Foam
{

/*---------------------------------------------------------------------------*\
                       Class stepDiagnostics Declaration
\*---------------------------------------------------------------------------*/

class stepDiagnostics
{
    // Private Member Functions

        //- Sum of f over the faces of some patches (global)
        template<class Function>
        static scalar patchSum
        (
            const fvMesh& mesh,
            const labelList& patches,
            const Function& f
        )
        {
            scalar sum = 0;
            for (const label patchi : patches)
            {
                const label n = mesh.boundary()[patchi].size();
                for (label facei = 0; facei < n; ++facei)
                {
                    sum += f(patchi, facei);
                }
            }
            return returnReduce(sum, sumOp<scalar>());
        }


public:

    // Public data

        scalar dpInletOutlet = 0;   //!< [Pa]
        scalar massFlowIn = 0;      //!< [kg/s]
        scalar massFlowOut = 0;     //!< [kg/s]
        scalar Hin = 0;             //!< [W]
        scalar Hout = 0;            //!< [W]
        scalar Tin = 0;             //!< [K]
        scalar Tout = 0;            //!< [K]
        scalar Qparticles = 0;      //!< [W]
        scalar Qconduction = 0;     //!< [W]
        scalar continuityError = 0; //!< [-]
        scalar courantMax = 0;      //!< [-]
        vector courantWhere = Zero; //!< centre of the cell that has it [m]
        scalar residualU = 0;       //!< [-]
        scalar residualH = 0;       //!< [-]
        scalar residualP = 0;       //!< [-]
        scalar residualPFinal = 0;  //!< [-]
        scalar flowSolved = -1;     //!< 1/0: the flow solved this step or not;
                                    //!< -1: every step (flowInterval 1, not reported)


    // Member Functions

        //- Evaluate the flow and energy diagnostics of the current state
        //  (collective). [in] the gas fields, patch roles and exchange
        //  fields of the step; [in] afterStep: false for the initial state
        //  (no time step taken: continuity error and Courant number are
        //  left at zero, and no time derivative is evaluated, which would
        //  start the Crank-Nicolson history early)
        void evaluate
        (
            const bool afterStep,
            const labelList& inletPatches,
            const labelList& outletPatches,
            const volScalarField& p,
            const volScalarField& T,
            const volScalarField& h,
            const volScalarField& epsRho,
            const volScalarField& epsAlpha,
            const surfaceScalarField& phi,
            const volScalarField& Qc,
            const volScalarField& QcT
        )
        {
            const fvMesh& mesh = p.mesh();
            const surfaceScalarField::Boundary& magSf =
                mesh.magSf().boundaryField();
            const surfaceScalarField::Boundary& phib = phi.boundaryField();

            const auto area = [&](label patchi, label facei)
            {
                return magSf[patchi][facei];
            };
            const auto pArea = [&](label patchi, label facei)
            {
                return p.boundaryField()[patchi][facei]*magSf[patchi][facei];
            };
            const scalar pIn =
                patchSum(mesh, inletPatches, pArea)
               /max(patchSum(mesh, inletPatches, area), VSMALL);
            const scalar pOut =
                patchSum(mesh, outletPatches, pArea)
               /max(patchSum(mesh, outletPatches, area), VSMALL);
            dpInletOutlet = pIn - pOut;

            const auto mass = [&](label patchi, label facei)
            {
                return phib[patchi][facei];
            };
            const auto enthalpy = [&](label patchi, label facei)
            {
                return phib[patchi][facei]*h.boundaryField()[patchi][facei];
            };
            const auto temperature = [&](label patchi, label facei)
            {
                return phib[patchi][facei]*T.boundaryField()[patchi][facei];
            };
            massFlowIn = -patchSum(mesh, inletPatches, mass);
            massFlowOut = patchSum(mesh, outletPatches, mass);
            Hin = -patchSum(mesh, inletPatches, enthalpy);
            Hout = patchSum(mesh, outletPatches, enthalpy);
            Tin = -patchSum(mesh, inletPatches, temperature)/max(massFlowIn, VSMALL);
            Tout = patchSum(mesh, outletPatches, temperature)/max(massFlowOut, VSMALL);

            Qparticles = gSum((QcT.primitiveField() - Qc.primitiveField()*T.primitiveField())*mesh.V().field());

            // Conduction into the domain, k dT/dn (outward normal), as the
            // laplacian of EEqn.H discretises it on the boundary
            scalar conduction = 0;
            forAll(mesh.boundary(), patchi)
            {
                if (mesh.boundary()[patchi].coupled())
                {
                    continue;
                }
                conduction += sum
                (
                    epsAlpha.boundaryField()[patchi]
                   *h.boundaryField()[patchi].snGrad()
                   *magSf[patchi]
                );
            }
            Qconduction = returnReduce(conduction, sumOp<scalar>());

            if (!afterStep)
            {
                continuityError = 0;
                courantMax = 0;
                courantWhere = Zero;
                return;
            }

            const scalar dt = mesh.time().deltaTValue();
            const volScalarField contErr(fvc::ddt(epsRho) + fvc::div(phi));
            continuityError =
                dt*gSum(mag(contErr.primitiveField())*mesh.V().field())
               /max(gSum(epsRho.primitiveField()*mesh.V().field()), VSMALL);

            const scalarField cellCourant
            (
                0.5*dt*fvc::surfaceSum(mag(phi))().primitiveField()
               /epsRho.primitiveField()/mesh.V().field()
            );
            courantMax = gMax(cellCourant);

            // Where it is (for the log: a diverging gas starts somewhere):
            // the centre of the cell, from the rank that holds it (the
            // lowest such rank)
            label local = -1;
            forAll(cellCourant, celli)
            {
                if (cellCourant[celli] == courantMax)
                {
                    local = celli;
                    break;
                }
            }
            label holder = local >= 0 ? Pstream::myProcNo() : Pstream::nProcs();
            reduce(holder, minOp<label>());
            courantWhere = Zero;
            if (holder == Pstream::myProcNo())
            {
                courantWhere = mesh.C()[local];
            }
            reduce(courantWhere, sumOp<vector>());
        }

        //- Write every value into a diagnostics map of the wire (keys kept
        //  across steps, so no allocation after the first)
        template<class Map>
        void fill(Map& map) const
        {
            map["dp_inlet_outlet"] = dpInletOutlet;
            map["mass_flow_in"] = massFlowIn;
            map["mass_flow_out"] = massFlowOut;
            map["H_in"] = Hin;
            map["H_out"] = Hout;
            map["T_in"] = Tin;
            map["T_out"] = Tout;
            map["Q_particles"] = Qparticles;
            map["Q_conduction"] = Qconduction;
            map["continuity_error"] = continuityError;
            map["courant_max"] = courantMax;
            map["residual_U"] = residualU;
            map["residual_h"] = residualH;
            map["residual_p"] = residualP;
            map["residual_p_final"] = residualPFinal;
            if (flowSolved >= 0) map["flow_solved"] = flowSolved;
        }

        //- One line for the log
        void print(Ostream& os) const
        {
            os  << "    dp = " << dpInletOutlet << " Pa, mass in/out = "
                << massFlowIn << '/' << massFlowOut << " kg/s, H in/out = "
                << Hin << '/' << Hout << " W, Q_particles = " << Qparticles
                << " W, T_out = " << Tout << " K, Co = " << courantMax
                << " at " << courantWhere << " m"
                << ", continuity " << continuityError << endl;
        }
};


// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

} // End namespace Foam

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

#endif

// ************************************************************************* //
