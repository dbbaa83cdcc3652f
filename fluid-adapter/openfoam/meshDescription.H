/*---------------------------------------------------------------------------*\
  bedsim: CFD-DEM heat transfer in beds of super-ellipsoid particles
  bedsimFoam, the OpenFOAM v1912 fluid backend
-------------------------------------------------------------------------------
License
    bedsimFoam links against OpenFOAM and is distributed under the terms of
    the GNU General Public License version 3 or later, as OpenFOAM is.

Description
    The MeshDescription message (proto/coupling.proto): cell count, cell
    centres and volumes in the global cell order, domain bounds, gravity,
    the boundary patches (name, role, area, face count) and the cell-lookup
    lattice. Collective: every rank calls it, the master fills the message.

\*---------------------------------------------------------------------------*/

#ifndef bedsimMeshDescription_H
#define bedsimMeshDescription_H

#include "fvCFD.H"

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

namespace Foam
{

//- Fill the MeshDescription (collective). [in] mesh, exchange (global
//  cell order), lattice, g [m/s^2]; [out] message: the master's message,
//  nullptr on the other ranks
inline void fillMeshDescription
(
    const fvMesh& mesh,
    fieldExchange& exchange,
    const cellLattice& lattice,
    const vector& g,
    ::bedsim::wire::pb::MeshDescription* message
)
{
    const bool master = Pstream::master();

    exchange.gather(mesh.C().primitiveField(), master ? message->mutable_centres() : nullptr);
    exchange.gather(mesh.V().field(), master ? message->mutable_volumes() : nullptr);

    const boundBox bounds(mesh.points(), true);

    // Patches: the same non-processor patches, in the same order, on every rank
    const polyBoundaryMesh& patches = mesh.boundaryMesh();
    List<word> kinds(patches.size());
    scalarList areas(patches.size(), Zero);
    labelList faceCounts(patches.size(), Zero);
    forAll(patches, patchi)
    {
        kinds[patchi] = patchKind(patches[patchi]);
        if (!kinds[patchi].empty())
        {
            areas[patchi] = returnReduce(sum(mesh.magSf().boundaryField()[patchi]), sumOp<scalar>());
            faceCounts[patchi] = returnReduce(patches[patchi].size(), sumOp<label>());
        }
    }

    if (!master)
    {
        return;
    }

    message->set_cell_count(std::uint64_t(exchange.nGlobal()));
    for (direction d = 0; d < vector::nComponents; ++d)
    {
        message->add_bounds_min(bounds.min()[d]);
        message->add_bounds_max(bounds.max()[d]);
        message->add_gravity(g[d]);
    }

    forAll(patches, patchi)
    {
        if (kinds[patchi].empty())
        {
            continue;
        }
        ::bedsim::wire::pb::Patch* patch = message->add_patches();
        patch->set_name(patches[patchi].name());
        patch->set_kind(kinds[patchi]);
        patch->set_area(areas[patchi]);
        patch->set_face_count(std::uint64_t(faceCounts[patchi]));
    }

    ::bedsim::wire::pb::Lattice* pbLattice = message->mutable_lattice();
    for (direction d = 0; d < vector::nComponents; ++d)
    {
        pbLattice->add_origin(lattice.origin()[d]);
        pbLattice->add_spacing(lattice.spacing()[d]);
        pbLattice->add_dimensions(std::uint32_t(lattice.dimensions()[d]));
    }
    const labelList& cells = lattice.cells();
    pbLattice->mutable_cell()->Reserve(int(cells.size()));
    for (const label celli : cells)
    {
        pbLattice->add_cell(std::int32_t(celli));
    }
}


// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

} // End namespace Foam

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

#endif

// ************************************************************************* //
