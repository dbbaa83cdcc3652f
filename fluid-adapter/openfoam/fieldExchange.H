/*---------------------------------------------------------------------------*\
  bedsim: CFD-DEM heat transfer in beds of super-ellipsoid particles
  bedsimFoam, the OpenFOAM v1912 fluid backend
-------------------------------------------------------------------------------
License
    bedsimFoam links against OpenFOAM and is distributed under the terms of
    the GNU General Public License version 3 or later, as OpenFOAM is.

Class
    Foam::fieldExchange

Description
    Moves per-cell fields between the wire arrays held by the master rank
    and the cells of every rank. The global cell order of the protocol is
    rank 0's cells, then rank 1's, and so on (OpenFOAM's globalIndex); in a
    serial run it is the mesh's own cell order.

    Wire arrays are packed doubles, vectors as x y z per cell, which is the
    memory layout of a List<vector>, so they are copied as blocks. The
    master's staging lists are kept between steps: no allocation per step
    once they have their size.

SourceFiles
    fieldExchange.H (header only: bedsimFoam is a single translation unit)

\*---------------------------------------------------------------------------*/

#ifndef fieldExchange_H
#define fieldExchange_H

#include "globalIndex.H"
#include "vectorField.H"

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

namespace Foam
{

/*---------------------------------------------------------------------------*\
                        Class fieldExchange Declaration
\*---------------------------------------------------------------------------*/

class fieldExchange
{
public:

    //- A packed array of doubles of the wire
    typedef google::protobuf::RepeatedField<double> wireArray;


private:

    // Private data

        //- Global cell numbering (rank order)
        const globalIndex cells_;

        //- Master's staging list for scalars (all cells)
        List<scalar> allScalar_;

        //- Master's staging list for vectors (all cells)
        List<vector> allVector_;


public:

    // Constructors

        //- Construct for the cells of a mesh (collective)
        explicit fieldExchange(const label nLocalCells)
        :
            cells_(nLocalCells),
            allScalar_(Pstream::master() ? cells_.size() : 0),
            allVector_(Pstream::master() ? cells_.size() : 0)
        {}


    // Member Functions

        //- The global cell numbering
        const globalIndex& cells() const { return cells_; }

        //- Number of cells over all ranks
        label nGlobal() const { return cells_.size(); }

        //- Distribute one value per cell (collective).
        //  [in] wire: the array on the master (ignored elsewhere);
        //  [out] local: this rank's cells
        void scatter(const wireArray* wire, scalarField& local)
        {
            if (Pstream::master())
            {
                std::copy(wire->begin(), wire->end(), allScalar_.begin());
            }
            cells_.scatter(allScalar_, local);
        }

        //- Distribute one vector (3 values) per cell (collective)
        void scatter(const wireArray* wire, vectorField& local)
        {
            if (Pstream::master())
            {
                std::copy
                (
                    wire->begin(),
                    wire->end(),
                    reinterpret_cast<scalar*>(allVector_.begin())
                );
            }
            cells_.scatter(allVector_, local);
        }

        //- Collect one value per cell onto the master (collective).
        //  [in] local: this rank's cells; [out] wire: the master's array
        void gather(const scalarField& local, wireArray* wire)
        {
            cells_.gather(local, allScalar_);
            if (Pstream::master())
            {
                wire->Resize(int(allScalar_.size()), 0.0);
                std::copy(allScalar_.begin(), allScalar_.end(), wire->begin());
            }
        }

        //- Collect one vector per cell onto the master (collective)
        void gather(const vectorField& local, wireArray* wire)
        {
            cells_.gather(local, allVector_);
            if (Pstream::master())
            {
                const scalar* first =
                    reinterpret_cast<const scalar*>(allVector_.cdata());
                const label n = vector::nComponents*allVector_.size();
                wire->Resize(int(n), 0.0);
                std::copy(first, first + n, wire->begin());
            }
        }
};


// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

} // End namespace Foam

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

#endif

// ************************************************************************* //
