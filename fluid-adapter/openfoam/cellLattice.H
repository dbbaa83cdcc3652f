/*---------------------------------------------------------------------------*\
  bedsim: CFD-DEM heat transfer in beds of super-ellipsoid particles
  bedsimFoam, the OpenFOAM v1912 fluid backend
-------------------------------------------------------------------------------
License
    bedsimFoam links against OpenFOAM and is distributed under the terms of
    the GNU General Public License version 3 or later, as OpenFOAM is.

Class
    Foam::cellLattice

Description
    The cell-lookup lattice of the MeshDescription (proto/coupling.proto,
    message Lattice): a uniform grid over the bounding box of the mesh whose
    voxel (i, j, k) holds the global index of the fluid cell that contains
    the voxel centre, or -1 outside the fluid domain, at index
    i + nx*(j + ny*k). With it the DEM maps any point to a fluid cell in
    O(1), whatever the mesh (DESIGN.md, wire protocol).

    Containment is decided by OpenFOAM's own search: polyMesh::findCell with
    the tetrahedral cell decomposition (CELL_TETS) and the mesh's cell
    octree. In parallel every rank tests the voxels inside its own bounding
    box and the results are combined on the master (the largest global index
    wins where a centre lies exactly on a processor boundary).

    Spacing: latticeSpacing from constant/bedsimProperties, or by default a
    quarter of the smallest cell size, the cube root of the smallest cell
    volume; per axis the spacing is shrunk so that a whole number of voxels
    covers the bounds.

SourceFiles
    cellLattice.H (header only: bedsimFoam is a single translation unit)

\*---------------------------------------------------------------------------*/

#ifndef cellLattice_H
#define cellLattice_H

#include "fvMesh.H"
#include "globalIndex.H"
#include "boundBox.H"

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

namespace Foam
{

/*---------------------------------------------------------------------------*\
                         Class cellLattice Declaration
\*---------------------------------------------------------------------------*/

class cellLattice
{
public:

    // Public constants

        //- Largest lattice accepted (voxels); beyond it the message and the
        //  search become unreasonable and latticeSpacing must grow
        static constexpr scalar maxVoxels = 2e8;


private:

    // Private data

        //- Lower corner of the lattice (the mesh bounds) [m]
        point origin_;

        //- Voxel edge lengths [m]
        vector spacing_;

        //- Voxels per axis
        FixedList<label, 3> n_;

        //- Global cell index per voxel (complete on the master only)
        labelList cell_;


public:

    // Constructors

        //- Build the lattice over the mesh bounds (collective).
        //  [in] mesh, [in] cells the global cell numbering,
        //  [in] requested voxel edge length h [m] (<= 0: the default)
        cellLattice
        (
            const fvMesh& mesh,
            const globalIndex& cells,
            const scalar h
        )
        :
            origin_(Zero),
            spacing_(Zero),
            n_(0),
            cell_()
        {
            const boundBox bounds(mesh.points(), true);

            scalar edge = h;
            if (edge <= 0)
            {
                edge = 0.25*Foam::cbrt(gMin(mesh.V().field()));
            }

            const vector span = bounds.span();
            scalar nTotal = 1;
            for (direction d = 0; d < vector::nComponents; ++d)
            {
                n_[d] = max(label(1), label(std::ceil(span[d]/edge - 1e-9)));
                spacing_[d] = span[d]/scalar(n_[d]);
                nTotal *= scalar(n_[d]);
            }
            origin_ = bounds.min();

            if (nTotal > maxVoxels)
            {
                FatalErrorInFunction
                    << "The cell-lookup lattice with spacing " << edge
                    << " m over the mesh bounds " << bounds << " would have "
                    << nTotal << " voxels (limit " << maxVoxels << ")."
                    << " Set a larger latticeSpacing in"
                    << " constant/bedsimProperties" << exit(FatalError);
            }

            cell_.setSize(n_[0]*n_[1]*n_[2], -1);

            // Voxels whose centres may lie in this rank's cells
            const boundBox local(mesh.points(), false);
            FixedList<label, 3> lo, hi;
            for (direction d = 0; d < vector::nComponents; ++d)
            {
                lo[d] = max
                (
                    label(0),
                    label(std::floor((local.min()[d] - origin_[d])/spacing_[d] - 0.5))
                );
                hi[d] = min
                (
                    n_[d] - 1,
                    label(std::ceil((local.max()[d] - origin_[d])/spacing_[d] - 0.5))
                );
            }

            for (label k = lo[2]; k <= hi[2]; ++k)
            {
                for (label j = lo[1]; j <= hi[1]; ++j)
                {
                    for (label i = lo[0]; i <= hi[0]; ++i)
                    {
                        const point centre
                        (
                            origin_.x() + (i + 0.5)*spacing_.x(),
                            origin_.y() + (j + 0.5)*spacing_.y(),
                            origin_.z() + (k + 0.5)*spacing_.z()
                        );
                        const label celli =
                            mesh.findCell(centre, polyMesh::CELL_TETS);
                        if (celli >= 0)
                        {
                            cell_[i + n_[0]*(j + n_[1]*k)] =
                                cells.toGlobal(celli);
                        }
                    }
                }
            }

            Pstream::listCombineGather(cell_, maxEqOp<label>());
        }


    // Member Functions

        //- Lower corner [m]
        const point& origin() const { return origin_; }

        //- Voxel edge lengths [m]
        const vector& spacing() const { return spacing_; }

        //- Voxels per axis
        const FixedList<label, 3>& dimensions() const { return n_; }

        //- Global cell index per voxel, -1 outside (valid on the master)
        const labelList& cells() const { return cell_; }

        //- Fraction of voxels inside the fluid (valid on the master)
        scalar coveredFraction() const
        {
            label inside = 0;
            forAll(cell_, i)
            {
                if (cell_[i] >= 0)
                {
                    ++inside;
                }
            }
            return cell_.empty() ? 0 : scalar(inside)/scalar(cell_.size());
        }
};


// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

} // End namespace Foam

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

#endif

// ************************************************************************* //
