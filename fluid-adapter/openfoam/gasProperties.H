/*---------------------------------------------------------------------------*\
  bedsim: CFD-DEM heat transfer in beds of super-ellipsoid particles
  bedsimFoam, the OpenFOAM v1912 fluid backend
-------------------------------------------------------------------------------
License
    bedsimFoam links against OpenFOAM and is distributed under the terms of
    the GNU General Public License version 3 or later, as OpenFOAM is.

Class
    Foam::gasProperties

Description
    Properties of the gas phase (air) at a constant thermodynamic pressure
    (low-Mach model, MODEL.md section 4):

        rho   = p0 M/(R T)          ideal gas
        mu, cp, kappa               the polynomials of Xia et al. as MODEL.md
                                    reads them, from the header all fluid
                                    backends share (common/gas_properties.hpp)
        h     = int_Tref^T cp dT    (J/kg), Tref = 298.15 K

    docs/fluid-openfoam.md compares the polynomials with air tables. The
    enthalpy integral is evaluated by 3-point Gauss-Legendre quadrature,
    exact for the quartic cp polynomial, so the energy equation can be
    solved in conservative form for h and T recovered from h by Newton
    iterations.

    Dictionary keys (constant/bedsimProperties):
        pressure0          p0 (Pa)
        molarMass          M (kg/mol)
        temperatureBounds  (Tmin Tmax)   optional, K; default (200 1500)

SourceFiles
    gasProperties.H (header only: bedsimFoam is a single translation unit)

\*---------------------------------------------------------------------------*/

#ifndef gasProperties_H
#define gasProperties_H

#include "dictionary.H"
#include "scalarList.H"
#include "volFields.H"

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

namespace Foam
{

/*---------------------------------------------------------------------------*\
                        Class gasProperties Declaration
\*---------------------------------------------------------------------------*/

class gasProperties
{
public:

    // Public constants

        //- Molar gas constant R [J/(mol K)] (CODATA 2018, exact)
        static constexpr scalar R = ::bedsim::fluid::kGasConstant;

        //- Reference temperature of the enthalpy, h(Tref) = 0 [K]
        static constexpr scalar Tref = 298.15;


private:

    // Private data

        //- Thermodynamic pressure p0 [Pa]
        scalar p0_;

        //- Molar mass M [kg/mol]
        scalar M_;

        //- Temperatures outside [Tmin, Tmax] are a numerical failure [K]
        scalar Tmin_;
        scalar Tmax_;


    // Private Member Functions

        //- int_Tref^T cp dT by 3-point Gauss-Legendre quadrature: exact for
        //  a polynomial cp of degree <= 5 (ours is quartic)
        static inline scalar cpIntegral(const scalar T)
        {
            static constexpr scalar x = 0.77459666924148337704;  // sqrt(3/5)
            const scalar half = 0.5*(T - Tref);
            const scalar mid = 0.5*(T + Tref);
            return half*
            (
                (5.0/9.0)*::bedsim::fluid::air_heat_capacity(mid - half*x)
              + (8.0/9.0)*::bedsim::fluid::air_heat_capacity(mid)
              + (5.0/9.0)*::bedsim::fluid::air_heat_capacity(mid + half*x)
            );
        }


public:

    // Constructors

        //- Construct from constant/bedsimProperties
        explicit gasProperties(const dictionary& dict)
        :
            p0_(dict.get<scalar>("pressure0")),
            M_(dict.get<scalar>("molarMass")),
            Tmin_(200),
            Tmax_(1500)
        {
            if (!(p0_ > 0) || !(M_ > 0))
            {
                FatalIOErrorInFunction(dict)
                    << "pressure0 = " << p0_ << " Pa and molarMass = " << M_
                    << " kg/mol must both be positive (e.g. 101325 and 0.028965"
                    << " for air)" << exit(FatalIOError);
            }
            scalarList bounds(2);
            bounds[0] = Tmin_;
            bounds[1] = Tmax_;
            dict.readIfPresent("temperatureBounds", bounds);
            if (bounds.size() != 2 || !(bounds[0] > 0) || !(bounds[1] > bounds[0]))
            {
                FatalIOErrorInFunction(dict)
                    << "temperatureBounds " << bounds << " K: expected"
                    << " (Tmin Tmax) with 0 < Tmin < Tmax, e.g. (200 1500)"
                    << exit(FatalIOError);
            }
            Tmin_ = bounds[0];
            Tmax_ = bounds[1];
        }


    // Member Functions

        //- Thermodynamic pressure p0 [Pa]
        scalar p0() const { return p0_; }

        //- Molar mass M [kg/mol]
        scalar molarMass() const { return M_; }

        //- Density rho(T) = p0 M/(R T) [kg/m^3]; [in] T [K]
        inline scalar rho(const scalar T) const
        {
            return ::bedsim::fluid::ideal_gas_density(p0_, T, M_);
        }

        //- Dynamic viscosity mu(T) [Pa s]; [in] T [K]
        inline scalar mu(const scalar T) const
        {
            return ::bedsim::fluid::air_viscosity(T);
        }

        //- Specific heat at constant pressure cp(T) [J/(kg K)]; [in] T [K]
        inline scalar cp(const scalar T) const
        {
            return ::bedsim::fluid::air_heat_capacity(T);
        }

        //- Thermal conductivity kappa(T) [W/(m K)]; [in] T [K]
        inline scalar kappa(const scalar T) const
        {
            return ::bedsim::fluid::air_conductivity(T);
        }

        //- Sensible enthalpy h(T) = int_Tref^T cp dT [J/kg]; [in] T [K]
        inline scalar h(const scalar T) const
        {
            return cpIntegral(T);
        }

        //- Temperature whose enthalpy is h [K], by Newton iterations on
        //  h(T) - h = 0 from the guess T0 (cp > 0: h is monotonic, so the
        //  iteration converges from any guess in the valid range).
        //  [in] h [J/kg], [in] T0 [K]. FatalError if it does not converge.
        inline scalar T(const scalar h, const scalar T0) const
        {
            scalar T = T0;
            for (label iter = 0; iter < 50; ++iter)
            {
                const scalar dT = (this->h(T) - h)/cp(T);
                T -= dT;
                if (mag(dT) <= 1e-11*T)
                {
                    return T;
                }
            }
            FatalErrorInFunction
                << "Newton iterations for T(h) did not converge: h = " << h
                << " J/kg, guess " << T0 << " K, last " << T << " K."
                << " The energy equation has produced an enthalpy far outside"
                << " the gas data; reduce the time step or check the heat"
                << " exchange fields sent by the DEM" << exit(FatalError);
            return T;
        }

        //- FatalError naming the cell if a temperature is outside the
        //  valid range [Tmin, Tmax]. [in] T [K], [in] where: field or patch
        void checkRange(const scalarField& T, const word& where) const
        {
            forAll(T, i)
            {
                if (!(T[i] >= Tmin_ && T[i] <= Tmax_))
                {
                    FatalErrorInFunction
                        << "Gas temperature " << T[i] << " K in " << where
                        << " element " << i << " is outside temperatureBounds ("
                        << Tmin_ << ' ' << Tmax_ << ") K: the energy equation"
                        << " diverged or the heat exchange fields are"
                        << " unphysical. Reduce the coupling time step, or"
                        << " widen temperatureBounds in"
                        << " constant/bedsimProperties if this is intended"
                        << exit(FatalError);
                }
            }
        }

        //- Evaluate rho, mu, kappa and cp from T in every cell and on every
        //  boundary face. [in] T [K]; [out] rho, mu, kappa, cp
        void correct
        (
            const volScalarField& T,
            volScalarField& rho,
            volScalarField& mu,
            volScalarField& kappa,
            volScalarField& cp
        ) const
        {
            checkRange(T.primitiveField(), T.name());
            evaluate(T.primitiveField(), rho.primitiveFieldRef(),
                mu.primitiveFieldRef(), kappa.primitiveFieldRef(),
                cp.primitiveFieldRef());

            forAll(T.boundaryField(), patchi)
            {
                const scalarField& Tp = T.boundaryField()[patchi];
                checkRange(Tp, T.name() + " patch " + T.mesh().boundary()[patchi].name());
                evaluate(Tp, rho.boundaryFieldRef()[patchi],
                    mu.boundaryFieldRef()[patchi],
                    kappa.boundaryFieldRef()[patchi],
                    cp.boundaryFieldRef()[patchi]);
            }
        }

        //- Enthalpy of each temperature. [in] T [K]; [out] h [J/kg]
        void hFromT(const scalarField& T, scalarField& h) const
        {
            forAll(T, i)
            {
                h[i] = this->h(T[i]);
            }
        }

        //- Temperature of each enthalpy, T used as the initial guess.
        //  [in] h [J/kg]; [in,out] T [K]
        void TFromH(const scalarField& h, scalarField& T) const
        {
            forAll(h, i)
            {
                T[i] = this->T(h[i], T[i]);
            }
        }


private:

        //- The property formulae over one list of temperatures
        void evaluate
        (
            const scalarField& T,
            scalarField& rho,
            scalarField& mu,
            scalarField& kappa,
            scalarField& cp
        ) const
        {
            forAll(T, i)
            {
                rho[i] = this->rho(T[i]);
                mu[i] = this->mu(T[i]);
                kappa[i] = this->kappa(T[i]);
                cp[i] = this->cp(T[i]);
            }
        }
};


// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

} // End namespace Foam

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

#endif

// ************************************************************************* //
