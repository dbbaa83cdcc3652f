/*---------------------------------------------------------------------------*\
  bedsim: CFD-DEM heat transfer in beds of super-ellipsoid particles
  bedsimFoam, the OpenFOAM v1912 fluid backend
-------------------------------------------------------------------------------
License
    bedsimFoam links against OpenFOAM and is distributed under the terms of
    the GNU General Public License version 3 or later, as OpenFOAM is.

Application
    bedsimFoam

Description
    Volume-averaged, low-Mach, variable-density gas solver for CFD-DEM
    coupling (MODEL.md section 4, momentum "model B" of section 5). The
    particles live in another process (bedsim-dem); every coupling step the
    DEM sends the voidage and the semi-implicit momentum and heat exchange
    fields over the bedsim wire (ZeroMQ + Protobuf, proto/), bedsimFoam
    advances the gas one time step and answers with the gas state.

        d(eps rho)/dt + div(eps rho U) = 0                            (Eq. 5)
        d(eps rho U)/dt + div(eps rho U U)
            = -grad p + div(eps tau) + eps rho g - Kd U + KdU + Fexp  (Eq. 6)
        d(eps rho h)/dt + div(eps rho U h)
            = div(eps kappa/cp grad h) + QcT - Qc T                   (Eq. 8)
        rho = p0 M/(R T),  mu(T), cp(T), kappa(T),  h = int cp dT

    PISO (nCorrectors from system/fvSolution PISO), time and space schemes
    from system/fvSchemes (the cases use Crank-Nicolson and a bounded
    QUICK-type convection scheme). U is the interstitial velocity, p the
    gauge pressure, T the gas temperature. docs/fluid-openfoam.md describes
    the discretisation, the boundary conditions, constant/bedsimProperties
    and the coupling.

Usage
    bedsimFoam -case DIR -endpoint ENDPOINT -caseHash HASH
               [-heartbeatMs N] [-resumeFrom PATH [-startHash HASH]] [-parallel]

    -startHash: the checkpoint is another run's, of that case hash (bedsim
    run --from): its fields start this case, whose bedsimProperties and
    time step (from the DEM's times) apply from the first step on.

    Like every OpenFOAM program it needs WM_PROJECT_DIR (Debian:
    /usr/share/openfoam) in its environment: OpenFOAM's static initialisers
    read etc/controlDict before main runs.

\*---------------------------------------------------------------------------*/

// The wire first: the OpenFOAM headers define macros (Log, ...) that must
// not reach the Protobuf headers
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <malloc.h>
#include <string>
#include <unistd.h>
#include <zmq.h>

#include "bedsim/wire/channel.hpp"
#include "bedsim/wire/error.hpp"
#include "bedsim/wire/message.hpp"
#include "common/gas_properties.hpp"

#include "fvCFD.H"
#include "pisoControl.H"

#include "gasProperties.H"
#include "boundaryConditions.H"
#include "cellLattice.H"
#include "fieldExchange.H"
#include "couplingLink.H"
#include "stepDiagnostics.H"
#include "checkpoint.H"
#include "meshDescription.H"
#include "rankWake.H"

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

namespace
{

namespace wire = ::bedsim::wire;
namespace pb = ::bedsim::wire::pb;

//- What the master tells every rank to do next
enum nextAction : Foam::label
{
    actStep = 0,
    actOutput = 1,
    actCheckpoint = 2,
    actStop = 3
};

//- Which ParticleToFluid arrays were sent (the others take defaults:
//  voidage 1, exchange 0)
enum arrayBit : Foam::label
{
    hasVoidage = 1,
    hasDrag = 2,
    hasDragVelocity = 4,
    hasExplicitForce = 8,
    hasHeat = 16,
    hasHeatTemperature = 32
};

//- A protocol violation by the other side
wire::WireError protocolError(const std::string& message)
{
    return wire::WireError(wire::ErrorKind::Protocol, message);
}

//- Milliseconds of a duration in seconds
std::chrono::milliseconds toMs(const Foam::scalar seconds)
{
    return std::chrono::milliseconds(static_cast<long long>(seconds*1000));
}

//- The solver proper; returns the exit status. Every error is caught here,
//  reported to the hub when it can be, and turned into a non-zero status.
int runSolver(Foam::argList& args)
{
    using namespace Foam;

    autoPtr<couplingLink> link;
    // Errors while reading the case are input errors, later ones numerical
    bool stepping = false;

    try
    {
        if (!args.found("endpoint") || !args.found("caseHash"))
        {
            FatalErrorInFunction
                << "bedsimFoam needs -endpoint ENDPOINT and -caseHash HASH"
                << " (the hub's socket and the case hash the orchestrator"
                << " computed); see bedsimFoam -help" << exit(FatalError);
        }
        const std::string endpoint(args.get<string>("endpoint"));
        const std::string caseHash(args.get<string>("caseHash"));
        const int heartbeatMs = args.getOrDefault<label>("heartbeatMs", 1000);

        // Connect first, so that a broken case can still be reported
        if (Pstream::master())
        {
            link.reset(new couplingLink(endpoint, caseHash, heartbeatMs));
        }

        if (!isDir(args.path()))
        {
            FatalErrorInFunction
                << "Case directory " << args.path() << " does not exist:"
                << " expected an OpenFOAM case (system/, constant/, 0/) with"
                << " its mesh generated (blockMesh; decomposePar for"
                << " -parallel)" << exit(FatalError);
        }
        if (!isFile(args.rootPath()/args.globalCaseName()/"system"/"controlDict"))
        {
            FatalErrorInFunction
                << "No system/controlDict in case "
                << args.rootPath()/args.globalCaseName()
                << ": expected an OpenFOAM case (system/, constant/, 0/)"
                << exit(FatalError);
        }

        const bool resume = args.found("resumeFrom");
        checkpointState resumeState;
        autoPtr<Time> runTimePtr;
        if (resume)
        {
            const fileName resumeDir(args.get<fileName>("resumeFrom"));
            const string startHash
            (
                args.found("startHash")
              ? string(args.get<string>("startHash")) : string(caseHash)
            );
            resumeState = readCheckpointState(resumeDir, startHash);
            runTimePtr = resumedTime(args, resumeState);
            restoreCheckpointFiles(resumeDir, runTimePtr());
            Info<< "Resuming from " << resumeDir << " at step "
                << resumeState.step << ", time " << resumeState.time
                << nl << endl;
        }
        else
        {
            Info<< "Create time\n" << endl;
            runTimePtr.reset(new Time(Time::controlDictName, args));
        }
        Time& runTime = runTimePtr();

        #include "createMesh.H"

        pisoControl piso(mesh);

        #include "createFields.H"

        fieldExchange exchange(mesh.nCells());
        const std::uint64_t nCells = std::uint64_t(exchange.nGlobal());
        stepDiagnostics diagnostics;
        // Reported from the first row on when the flow may be skipped
        if (flowInterval > 1) diagnostics.flowSolved = 1;
        scalarField epsBefore(eps.primitiveField());
        bool bedFrozen = false;

        // Handshake: Hello both ways, then the mesh
        if (Pstream::master())
        {
            Info<< "Connecting to the hub at " << endpoint << nl << endl;
            link->handshake(toMs(handshakeTimeout));
        }

        Info<< "Building the cell-lookup lattice" << endl;
        const cellLattice lattice(mesh, exchange.cells(), latticeSpacing);
        Info<< "    " << lattice.dimensions() << " voxels of "
            << lattice.spacing() << " m" << nl << endl;

        {
            pb::MeshDescription* message =
                Pstream::master() ? link->control().mutable_mesh() : nullptr;
            fillMeshDescription(mesh, exchange, lattice, g.value(), message);
        }
        if (Pstream::master())
        {
            link->sendControl(pb::ROLE_DEM);
            const pb::Envelope& reply = link->receive(toMs(handshakeTimeout), nCells);
            if (!reply.has_ack())
            {
                throw protocolError
                (
                    std::string("bedsimFoam sent its MeshDescription and"
                        " expected an Ack from the DEM, got a '")
                  + wire::payload_name(reply) + "' message"
                );
            }
            Info<< "Mesh accepted: " << reply.ack().what() << nl << endl;
        }

        // The other ranks sleep while the DEM steps (rankWake.H)
        rankWake wake;

        // The coupling loop
        bool started = resume;
        label lastStep = resume ? resumeState.step : -1;
        scalar lastTime = resume ? resumeState.time : runTime.value();
        stepping = true;

        while (true)
        {
            label action = actStop;
            label step = 0;
            scalar time = 0;
            fileName path;
            label present = 0;

            if (Pstream::master())
            {
                // The first step follows the DEM's settling, which may take
                // hours for a big bed: wait as long as the hub lives (its
                // heartbeats say so); later steps within stepTimeout
                const pb::Envelope& in = link->receive
                (
                    started ? toMs(stepTimeout) : toMs(30*24*3600.0),
                    nCells
                );
                if (in.has_particle_to_fluid())
                {
                    const pb::ParticleToFluid& ptf = in.particle_to_fluid();
                    action = actStep;
                    step = label(ptf.step());
                    time = ptf.time();
                    const label expected = started ? lastStep + 1 : 0;
                    if (step != expected)
                    {
                        throw protocolError
                        (
                            "bedsimFoam received ParticleToFluid for step "
                          + std::to_string(step) + ", expected step "
                          + std::to_string(expected)
                          + " (steps start at 0, or after a resume at the"
                            " checkpoint's step + 1, and increase by 1)"
                        );
                    }
                    if (started && !(time > lastTime))
                    {
                        throw protocolError
                        (
                            "bedsimFoam received step " + std::to_string(step)
                          + " at time " + std::to_string(time)
                          + " s, not after the previous step's "
                          + std::to_string(lastTime) + " s"
                        );
                    }
                    present =
                        (ptf.voidage_size() ? hasVoidage : 0)
                      | (ptf.drag_coefficient_size() ? hasDrag : 0)
                      | (ptf.drag_coefficient_velocity_size() ? hasDragVelocity : 0)
                      | (ptf.explicit_force_size() ? hasExplicitForce : 0)
                      | (ptf.heat_coefficient_size() ? hasHeat : 0)
                      | (ptf.heat_coefficient_temperature_size() ? hasHeatTemperature : 0);
                }
                else if (in.has_control())
                {
                    const pb::Control& control = in.control();
                    switch (control.kind())
                    {
                        case pb::Control::KIND_STOP:
                            action = actStop;
                            break;
                        case pb::Control::KIND_OUTPUT:
                            action = actOutput;
                            path = control.path();
                            break;
                        case pb::Control::KIND_CHECKPOINT:
                            action = actCheckpoint;
                            path = control.path();
                            if (path.empty())
                            {
                                throw protocolError
                                (
                                    "CHECKPOINT without a path: the Control"
                                    " message must name the directory to"
                                    " write the checkpoint into"
                                );
                            }
                            break;
                        default:
                            throw protocolError
                            (
                                "bedsimFoam does not handle Control kind "
                              + pb::Control::Kind_Name(control.kind())
                              + " (it handles STOP, OUTPUT and CHECKPOINT;"
                                " resume by relaunching with -resumeFrom)"
                            );
                    }
                }
                else
                {
                    throw protocolError
                    (
                        std::string("bedsimFoam expected ParticleToFluid or"
                            " Control, got a '")
                      + wire::payload_name(in) + "' message"
                    );
                }
            }

            wake.wake();
            wake.wait();
            Pstream::scatter(action);

            if (action == actStop)
            {
                if (Pstream::master())
                {
                    link->ack("stopped");
                }
                Info<< "Stop requested\n" << endl;
                break;
            }
            else if (action == actOutput)
            {
                // With a path: the fields of this time into the case (for
                // ParaView); always: the last step's diagnostics in the Ack
                // (the series of the run)
                Pstream::scatter(path);
                if (!path.empty())
                {
                    runTime.writeNow();
                }
                if (Pstream::master())
                {
                    link->ack
                    (
                        path.empty()
                      ? "diagnostics at time " + runTime.timeName()
                      : "fields written at time " + runTime.timeName(),
                        [&](google::protobuf::Map<std::string, double>& map)
                        {
                            diagnostics.fill(map);
                        }
                    );
                }
                continue;
            }
            else if (action == actCheckpoint)
            {
                Pstream::scatter(path);
                checkpointState state;
                state.step = lastStep;
                state.time = runTime.value();
                state.deltaT = runTime.deltaTValue();
                state.deltaT0 = runTime.deltaT0Value();
                state.nProcs = Pstream::nProcs();
                state.caseHash = caseHash;
                writeCheckpoint(mesh, path, state);
                // Every rank has written before the Ack goes out
                reduce(state.step, maxOp<label>());
                if (Pstream::master())
                {
                    link->ack("checkpoint written to " + path);
                }
                Info<< "Checkpoint written to " << path << nl << endl;
                continue;
            }

            // A coupling step
            Pstream::scatter(step);
            Pstream::scatter(time);
            Pstream::scatter(present);

            if (step > 0)
            {
                runTime.setDeltaT(time - lastTime, false);
                ++runTime;
                // The DEM's clock is the one clock: no drift from the sum
                runTime.setTime(time, runTime.timeIndex());
            }
            else if (time != runTime.value())
            {
                runTime.setTime(time, runTime.timeIndex());
            }

            Info<< "Step " << step << ", time = " << runTime.timeName()
                << " s, deltaT = " << runTime.deltaTValue() << " s" << endl;

            {
                const pb::ParticleToFluid* ptf =
                    Pstream::master() ? &link->last().particle_to_fluid() : nullptr;

                // The voidage of the step before, to tell a bed that holds still,
                // and whether the DEM has frozen it (docs/heat.md "Frozen bed")
                epsBefore = eps.primitiveField();
                label frozenFlag = 0;
                if (ptf)
                {
                    const auto it = ptf->diagnostics().find("frozen");
                    frozenFlag = it != ptf->diagnostics().end() && it->second > 0.5;
                }
                reduce(frozenFlag, maxOp<label>());
                bedFrozen = frozenFlag > 0;
                if (present & hasVoidage)
                {
                    exchange.scatter(ptf ? &ptf->voidage() : nullptr, eps.primitiveFieldRef());
                }
                else
                {
                    eps.primitiveFieldRef() = 1;
                }
                if (present & hasDrag)
                {
                    exchange.scatter(ptf ? &ptf->drag_coefficient() : nullptr, Kd.primitiveFieldRef());
                }
                else
                {
                    Kd.primitiveFieldRef() = 0;
                }
                if (present & hasDragVelocity)
                {
                    exchange.scatter(ptf ? &ptf->drag_coefficient_velocity() : nullptr, KdU.primitiveFieldRef());
                }
                else
                {
                    KdU.primitiveFieldRef() = Zero;
                }
                if (present & hasExplicitForce)
                {
                    exchange.scatter(ptf ? &ptf->explicit_force() : nullptr, Fexp.primitiveFieldRef());
                }
                else
                {
                    Fexp.primitiveFieldRef() = Zero;
                }
                if (present & hasHeat)
                {
                    exchange.scatter(ptf ? &ptf->heat_coefficient() : nullptr, Qc.primitiveFieldRef());
                }
                else
                {
                    Qc.primitiveFieldRef() = 0;
                }
                if (present & hasHeatTemperature)
                {
                    exchange.scatter(ptf ? &ptf->heat_coefficient_temperature() : nullptr, QcT.primitiveFieldRef());
                }
                else
                {
                    QcT.primitiveFieldRef() = 0;
                }
            }

            const scalar epsMin = gMin(eps.primitiveField());
            if (!(epsMin > 0) || !(gMax(eps.primitiveField()) <= 1))
            {
                throw protocolError
                (
                    "bedsimFoam received a voidage outside (0, 1] at step "
                  + std::to_string(step) + " (min "
                  + std::to_string(epsMin) + "): a cell is over-full or"
                    " the voidage array is garbage"
                );
            }

            eps.correctBoundaryConditions();
            Kd.correctBoundaryConditions();
            KdU.correctBoundaryConditions();
            Fexp.correctBoundaryConditions();
            Qc.correctBoundaryConditions();
            QcT.correctBoundaryConditions();
            imposeInletConditions
            (
                inletPatches,
                eps,
                inletVelocity,
                inletTemperature,
                U,
                T
            );

            if (step == 0 && !started)
            {
                // The initial gas state with the DEM's first voidage: the
                // mass flux of the initial velocity field, no time step
                gas.correct(T, rho, mu, kappa, cp);
                epsRho = eps*rho;
                phi = fvc::flux(epsRho*U);
                updateEnthalpyBoundary(gas, T, cp, h);
            }
            else
            {
                #include "epsRhoEqn.H"
                #include "EEqn.H"

                // While the DEM's bed is frozen and its voidage holds, the
                // flow is solved every flowInterval steps, the energy
                // equation every step
                // (docs/fluid-openfoam.md). The rule depends on the step
                // number and the fields alone: a resumed run takes the same.
                const bool voidageHeld =
                    gMax(mag(eps.primitiveField() - epsBefore)()) == 0;
                const bool solveFlow =
                    flowInterval == 1 || !bedFrozen || !voidageHeld
                 || step % flowInterval == 0;
                if (flowInterval > 1) diagnostics.flowSolved = solveFlow ? 1 : 0;
                if (solveFlow)
                {
                    #include "UEqn.H"

                    while (piso.correct())
                    {
                        #include "pEqn.H"
                    }
                }
                else
                {
                    // The time schemes' own records (the old-time levels and
                    // Crank-Nicolson's ddt0 fields of the flow's terms) are
                    // kept step by step, as a solved step keeps them, so a
                    // checkpoint taken here resumes to the same bits
                    const fvVectorMatrix ddtU(fvm::ddt(epsRho, U));
                    const surfaceScalarField ddtPhi(fvc::ddtCorr(epsRho, U, phi));
                    const volScalarField ddtEpsRho(fvc::ddt(epsRho));
                }
            }

            started = true;
            lastStep = step;
            lastTime = time;

            const volScalarField epsAlpha("epsAlpha", eps*kappa/cp);
            diagnostics.evaluate
            (
                step > 0,
                inletPatches,
                outletPatches,
                p,
                T,
                h,
                epsRho,
                epsAlpha,
                phi,
                Qc,
                QcT
            );
            diagnostics.print(Info);

            // The answer: the gas state of this step
            const volVectorField gradp(fvc::grad(p));
            pb::FluidToParticle* ftp =
                Pstream::master()
              ? link->stepOut().mutable_fluid_to_particle()
              : nullptr;
            exchange.gather(U.primitiveField(), ftp ? ftp->mutable_velocity() : nullptr);
            exchange.gather(T.primitiveField(), ftp ? ftp->mutable_temperature() : nullptr);
            exchange.gather(rho.primitiveField(), ftp ? ftp->mutable_density() : nullptr);
            exchange.gather(mu.primitiveField(), ftp ? ftp->mutable_viscosity() : nullptr);
            exchange.gather(kappa.primitiveField(), ftp ? ftp->mutable_conductivity() : nullptr);
            exchange.gather(cp.primitiveField(), ftp ? ftp->mutable_heat_capacity() : nullptr);
            exchange.gather(gradp.primitiveField(), ftp ? ftp->mutable_pressure_gradient() : nullptr);
            if (Pstream::master())
            {
                ftp->set_step(std::uint64_t(step));
                ftp->set_time(time);
                diagnostics.fill(*ftp->mutable_diagnostics());
                link->sendStep();
            }
        }

        runTime.printExecutionTime(Info);
        Info<< "End\n" << endl;
        return 0;
    }
    catch (const wire::WireError& err)
    {
        Perr<< nl << "bedsimFoam: wire error (" << wire::to_string(err.kind())
            << "): " << err.what() << nl << endl;
        if
        (
            link.valid()
         && err.kind() != wire::ErrorKind::PeerGone
         && err.kind() != wire::ErrorKind::Remote
        )
        {
            link->sendError(wire::error_code(err.kind()), err.what());
        }
    }
    catch (const Foam::IOerror& err)
    {
        Perr<< nl << "bedsimFoam: " << err << nl << endl;
        if (link.valid())
        {
            link->sendError(pb::Error::CODE_IO, err.message());
        }
    }
    catch (const Foam::error& err)
    {
        Perr<< nl << "bedsimFoam: " << err << nl << endl;
        if (link.valid())
        {
            link->sendError
            (
                stepping ? pb::Error::CODE_NUMERICAL : pb::Error::CODE_IO,
                err.message()
            );
        }
    }
    catch (const std::exception& err)
    {
        Perr<< nl << "bedsimFoam: internal error: " << err.what() << nl << endl;
        if (link.valid())
        {
            link->sendError(pb::Error::CODE_INTERNAL, err.what());
        }
    }

    // The link (its linger delivers the Error) closes on the way out
    return 1;
}

} // End anonymous namespace


// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

int main(int argc, char *argv[])
{
    using namespace Foam;

    argList::addNote
    (
        "Volume-averaged low-Mach gas solver coupled over the bedsim wire"
        " to a DEM heat-transfer server (CFD-DEM)."
    );
    argList::noFunctionObjects();
    argList::addOption
    (
        "endpoint",
        "ENDPOINT",
        "ZeroMQ endpoint of the hub (e.g. ipc:///tmp/bedsim-1/hub)"
    );
    argList::addOption
    (
        "caseHash",
        "HASH",
        "SHA-256 of the resolved case, compared in the handshake"
    );
    argList::addOption
    (
        "heartbeatMs",
        "N",
        "ZMTP heartbeat interval in ms (default 1000; 5 missed = hub gone)"
    );
    argList::addOption
    (
        "resumeFrom",
        "PATH",
        "Resume from the checkpoint written into PATH by CHECKPOINT"
    );
    argList::addOption
    (
        "startHash",
        "HASH",
        "With -resumeFrom: the checkpoint is another run's, of case hash HASH"
        " (bedsim run --from); this case starts from its fields"
    );

    // Every step allocates and frees field temporaries of a few 100 kB: keep
    // them on the heap instead of glibc's default of mapping and unmapping
    // each one (page faults on every step; DESIGN.md notes the same cliff for
    // large messages)
    ::mallopt(M_MMAP_THRESHOLD, 256*1024*1024);
    ::mallopt(M_TRIM_THRESHOLD, 512*1024*1024);

    FatalError.throwExceptions();
    FatalIOError.throwExceptions();

    autoPtr<argList> argsPtr;
    try
    {
        argsPtr.reset(new argList(argc, argv));
    }
    catch (const Foam::error& err)
    {
        Perr<< nl << "bedsimFoam: " << err << nl << endl;
        UPstream::exit(1);
    }

    const int status = runSolver(argsPtr());
    if (status != 0)
    {
        // Give the master, which may be reporting the same error to the
        // hub, time to do so before the whole job is taken down
        if (Pstream::parRun() && !Pstream::master())
        {
            ::sleep(3);
        }
        // Not through ~argList: it finalises with status 0
        UPstream::exit(status);
    }
    return 0;
}


// ************************************************************************* //
