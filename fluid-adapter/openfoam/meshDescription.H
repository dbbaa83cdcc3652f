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
#include "syncTools.H"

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

    // The cells' faces for the DEM's exact point location (proto CellFaces): per local cell
    // its faces as planes (unit normal out of the cell, n . face centre) and the global index
    // of the cell across each (-1 on a non-coupled boundary; across a processor patch the
    // other rank's cell, by a swap of the boundary faces' owners).
    const globalIndex& globalCells = exchange.cells();
    const labelList& owner = mesh.faceOwner();
    const labelList& neighbour = mesh.faceNeighbour();
    const vectorField& faceCentres = mesh.faceCentres();
    const vectorField& faceAreas = mesh.faceAreas();
    const label nInternal = mesh.nInternalFaces();
    labelList boundaryNeighbour(mesh.nFaces() - nInternal);
    forAll(boundaryNeighbour, bfacei)
    {
        boundaryNeighbour[bfacei] = globalCells.toGlobal(owner[nInternal + bfacei]);
    }
    syncTools::swapBoundaryFaceList(mesh, boundaryNeighbour);
    forAll(mesh.boundaryMesh(), patchi)
    {
        const polyPatch& pp = mesh.boundaryMesh()[patchi];
        if (!pp.coupled())
        {
            for (label facei = pp.start(); facei < pp.start() + pp.size(); ++facei)
            {
                boundaryNeighbour[facei - nInternal] = -1;
            }
        }
    }
    const cellList& cellFaces = mesh.cells();
    labelList localCount(mesh.nCells());
    DynamicList<scalar> localPlanes(4*6*mesh.nCells());
    DynamicList<label> localNeighbours(6*mesh.nCells());
    forAll(cellFaces, celli)
    {
        localCount[celli] = cellFaces[celli].size();
        for (const label facei : cellFaces[celli])
        {
            const bool own = owner[facei] == celli;
            vector n = faceAreas[facei]/mag(faceAreas[facei]);
            if (!own)
            {
                n = -n;
            }
            localPlanes.append(n.x());
            localPlanes.append(n.y());
            localPlanes.append(n.z());
            localPlanes.append(n & faceCentres[facei]);
            label across = -1;
            if (facei < nInternal)
            {
                across = globalCells.toGlobal(own ? neighbour[facei] : owner[facei]);
            }
            else
            {
                across = boundaryNeighbour[facei - nInternal];
            }
            localNeighbours.append(across);
        }
    }
    List<labelList> allCounts(Pstream::nProcs());
    List<scalarList> allPlanes(Pstream::nProcs());
    List<labelList> allNeighbours(Pstream::nProcs());
    allCounts[Pstream::myProcNo()] = localCount;
    allPlanes[Pstream::myProcNo()] = localPlanes;
    allNeighbours[Pstream::myProcNo()] = localNeighbours;
    Pstream::gatherList(allCounts);
    Pstream::gatherList(allPlanes);
    Pstream::gatherList(allNeighbours);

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
    ::bedsim::wire::pb::CellFaces* faces = message->mutable_faces();
    std::uint64_t offset = 0;
    faces->add_offset(offset);
    for (const labelList& counts : allCounts)
    {
        for (const label n : counts)
        {
            offset += std::uint64_t(n);
            faces->add_offset(offset);
        }
    }
    faces->mutable_plane()->Reserve(int(4*offset));
    faces->mutable_neighbour()->Reserve(int(offset));
    for (const scalarList& planes : allPlanes)
    {
        for (const scalar q : planes)
        {
            faces->add_plane(q);
        }
    }
    for (const labelList& neighbours : allNeighbours)
    {
        for (const label c : neighbours)
        {
            faces->add_neighbour(std::int32_t(c));
        }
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
