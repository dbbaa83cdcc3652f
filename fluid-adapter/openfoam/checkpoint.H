/*---------------------------------------------------------------------------*\
  bedsim: CFD-DEM heat transfer in beds of super-ellipsoid particles
  bedsimFoam, the OpenFOAM v1912 fluid backend
-------------------------------------------------------------------------------
License
    bedsimFoam links against OpenFOAM and is distributed under the terms of
    the GNU General Public License version 3 or later, as OpenFOAM is.

Description
    Checkpoint and resume, bit for bit.

    A checkpoint directory holds
        bedsimFoamState        step, time, deltaT, deltaT0, ranks, case hash
                               (17 significant digits: doubles round-trip)
        <field files>          serial run: every AUTO_WRITE field of the
                               mesh registry in binary format, with the
                               old-time levels (U_0, ...) and the
                               Crank-Nicolson ddt0(...) fields OpenFOAM
                               keeps for its time schemes
        processorN/<fields>    parallel run: the same per rank

    Resume (-resumeFrom DIR) builds the run time from system/controlDict
    with startFrom startTime, startTime = the checkpoint time and deltaT =
    the last step's deltaT (exact doubles, not text), copies the field files
    into that time directory of the case and lets OpenFOAM's restart logic
    read them: the fields with their old-time levels, the ddt0 fields of the
    Crank-Nicolson scheme (CrankNicolsonDdtScheme reads them at the start
    time), so the next step is the step the uninterrupted run would take.
    (Crank-Nicolson treats its first two steps specially: a checkpoint at
    step 1 resumes with the full off-centring already in effect.)

\*---------------------------------------------------------------------------*/

#ifndef bedsimCheckpoint_H
#define bedsimCheckpoint_H

#include "fvCFD.H"
#include "OFstream.H"
#include "IFstream.H"
#include "OSspecific.H"

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

namespace Foam
{

//- The scalars that restore the run time and the coupling sequence
struct checkpointState
{
    label step = 0;         //!< last coupling step solved
    scalar time = 0;        //!< its time [s]
    scalar deltaT = 0;      //!< its time step [s]
    scalar deltaT0 = 0;     //!< the step before [s]
    label nProcs = 1;       //!< ranks that wrote it
    string caseHash;        //!< case hash of the run that wrote it
};


//- Name of the state file in a checkpoint directory
inline word checkpointStateName()
{
    return "bedsimFoamState";
}


//- This rank's directory inside a checkpoint directory
inline fileName checkpointRankDir(const fileName& dir)
{
    return Pstream::parRun()
      ? dir/("processor" + Foam::name(Pstream::myProcNo()))
      : dir;
}


//- Read the state file of a checkpoint (every rank reads it).
//  FatalIOError if missing or inconsistent with this run.
inline checkpointState readCheckpointState
(
    const fileName& dir,
    const string& caseHash
)
{
    const fileName file(dir/checkpointStateName());
    if (!isFile(file))
    {
        FatalErrorInFunction
            << "No checkpoint at " << dir << ": expected the file " << file
            << " written by CHECKPOINT. Give -resumeFrom the directory that"
            << " was the path of a CHECKPOINT control message"
            << exit(FatalError);
    }
    IFstream is(file);
    const dictionary dict(is);

    checkpointState state;
    state.step = dict.get<label>("step");
    state.time = dict.get<scalar>("time");
    state.deltaT = dict.get<scalar>("deltaT");
    state.deltaT0 = dict.get<scalar>("deltaT0");
    state.nProcs = dict.get<label>("nProcs");
    state.caseHash = dict.get<string>("caseHash");

    if (state.nProcs != Pstream::nProcs())
    {
        FatalIOErrorInFunction(dict)
            << "Checkpoint " << dir << " was written by " << state.nProcs
            << " rank(s); this run has " << Pstream::nProcs() << ". Resume"
            << " with the same decomposition" << exit(FatalIOError);
    }
    if (state.caseHash != caseHash)
    {
        FatalIOErrorInFunction(dict)
            << "Checkpoint " << dir << " belongs to case hash '"
            << state.caseHash << "', this run has '" << caseHash << "'."
            << " Resume with the case that wrote the checkpoint"
            << exit(FatalIOError);
    }
    return state;
}


//- The run time of a resumed run: system/controlDict with startFrom
//  startTime, startTime and deltaT of the checkpoint
inline autoPtr<Time> resumedTime
(
    const argList& args,
    const checkpointState& state
)
{
    const fileName controlDictPath
    (
        args.rootPath()/args.globalCaseName()/"system"/Time::controlDictName
    );
    IFstream is(controlDictPath);
    if (!is.good())
    {
        FatalIOErrorInFunction(is)
            << "Cannot read " << controlDictPath << exit(FatalIOError);
    }
    dictionary controlDict(is);
    controlDict.set("startFrom", word("startTime"));
    // As tokens: dictionary::set(key, scalar) goes through text with 6 digits
    controlDict.set(new primitiveEntry("startTime", token(state.time)));
    controlDict.set(new primitiveEntry("deltaT", token(state.deltaT)));

    return autoPtr<Time>::New
    (
        controlDict,
        args.rootPath(),
        args.caseName(),
        "system",
        "constant",
        false,
        true
    );
}


//- Copy this rank's checkpoint files into the current time directory
inline void restoreCheckpointFiles(const fileName& dir, const Time& runTime)
{
    const fileName source(checkpointRankDir(dir));
    const fileName target(runTime.timePath());
    if (!isDir(source))
    {
        FatalErrorInFunction
            << "Checkpoint directory " << source << " is missing"
            << exit(FatalError);
    }
    mkDir(target);
    const fileNameList files(readDir(source, fileName::FILE));
    for (const fileName& f : files)
    {
        if (!Pstream::parRun() && f == checkpointStateName())
        {
            continue;
        }
        if (!cp(source/f, target/f))
        {
            FatalErrorInFunction
                << "Cannot copy " << source/f << " to " << target/f
                << exit(FatalError);
        }
    }
}


//- Write a checkpoint into dir (collective). Every rank writes its
//  AUTO_WRITE fields in binary (exact); the master writes the state.
//  FatalError if a file cannot be written.
inline void writeCheckpoint
(
    const fvMesh& mesh,
    const fileName& dir,
    const checkpointState& state
)
{
    const fileName rankDir(checkpointRankDir(dir));
    if (!mkDir(rankDir))
    {
        FatalErrorInFunction
            << "Cannot create the checkpoint directory " << rankDir
            << exit(FatalError);
    }

    const wordList names(mesh.sortedNames());
    for (const word& name : names)
    {
        const regIOobject* obj = mesh.cfindObject<regIOobject>(name);
        if
        (
            !obj
         || obj->writeOpt() != IOobject::AUTO_WRITE
         || !(
                isA<volScalarField>(*obj)
             || isA<volVectorField>(*obj)
             || isA<surfaceScalarField>(*obj)
            )
        )
        {
            continue;
        }

        OFstream os(rankDir/name, IOstream::BINARY);
        // Uniform values and scalars are written as text: with 17
        // significant digits a double reads back bit for bit
        os.precision(std::numeric_limits<double>::max_digits10);
        if (!os.good() || !obj->writeHeader(os) || !obj->writeData(os))
        {
            FatalErrorInFunction
                << "Cannot write " << rankDir/name << exit(FatalError);
        }
        IOobject::writeEndDivider(os);
    }

    if (Pstream::master())
    {
        OFstream os(dir/checkpointStateName());
        os.precision(std::numeric_limits<double>::max_digits10);
        IOobject::writeBanner(os);
        os.writeEntry("step", state.step);
        os.writeEntry("time", state.time);
        os.writeEntry("deltaT", state.deltaT);
        os.writeEntry("deltaT0", state.deltaT0);
        os.writeEntry("nProcs", state.nProcs);
        os.writeEntry("caseHash", state.caseHash);
        if (!os.good())
        {
            FatalErrorInFunction
                << "Cannot write " << dir/checkpointStateName()
                << exit(FatalError);
        }
    }
}


// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

} // End namespace Foam

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

#endif

// ************************************************************************* //
