/*---------------------------------------------------------------------------*\
  bedsim: CFD-DEM heat transfer in beds of super-ellipsoid particles
  bedsimFoam, the OpenFOAM v1912 fluid backend
-------------------------------------------------------------------------------
License
    bedsimFoam links against OpenFOAM and is distributed under the terms of
    the GNU General Public License version 3 or later, as OpenFOAM is.

Class
    Foam::couplingLink

Description
    bedsimFoam's end of the coupling protocol (proto/coupling.proto): one
    wire::Peer with the fluid role connected to the hub (the orchestrator),
    held by the master rank only.

    Conversation, in order (docs/protocol.md):
      1. fluid -> hub   Hello;  hub -> fluid  Hello (checked: protocol
                        version, schema hash, case hash; a mismatch throws)
      2. fluid -> DEM   MeshDescription;  DEM -> fluid  Ack (or Error)
      3. per coupling step k:
                        DEM -> fluid ParticleToFluid(k),
                        fluid -> DEM FluidToParticle(k)
      4. hub -> fluid   Control (output, checkpoint, stop), answered by Ack
                        (OUTPUT's Ack carries the last step's diagnostics)
    Any failure on our side is reported with an Error message before exit.

    The envelopes are kept and reused (a fresh message per step costs far
    more, DESIGN.md): one for the per-step FluidToParticle, one for the
    occasional Hello, mesh, Ack and Error, one for what is received.

SourceFiles
    couplingLink.H (header only: bedsimFoam is a single translation unit)

\*---------------------------------------------------------------------------*/

#ifndef couplingLink_H
#define couplingLink_H

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

namespace Foam
{

/*---------------------------------------------------------------------------*\
                        Class couplingLink Declaration
\*---------------------------------------------------------------------------*/

class couplingLink
{
    // Private data

        //- The socket to the hub
        ::bedsim::wire::Peer peer_;

        //- Case hash given on the command line (compared in the handshake)
        std::string caseHash_;

        //- The last message received
        ::bedsim::wire::pb::Envelope in_;

        //- Reused for every FluidToParticle
        ::bedsim::wire::pb::Envelope stepOut_;

        //- Reused for Hello, MeshDescription, Ack and Error
        ::bedsim::wire::pb::Envelope controlOut_;


public:

    // Constructors

        //- Connect to the hub at endpoint. [in] heartbeatMs: ZMTP heartbeat
        //  interval [ms]; a hub silent for five intervals counts as gone
        couplingLink
        (
            const std::string& endpoint,
            const std::string& caseHash,
            const int heartbeatMs
        )
        :
            peer_(endpoint, ::bedsim::wire::pb::ROLE_FLUID, options(heartbeatMs)),
            caseHash_(caseHash)
        {}

        //- Channel options for a heartbeat interval [ms]
        static ::bedsim::wire::ChannelOptions options(const int heartbeatMs)
        {
            ::bedsim::wire::ChannelOptions opts;
            if (heartbeatMs > 0)
            {
                opts.heartbeat_interval_ms = heartbeatMs;
                opts.heartbeat_timeout_ms = 5*heartbeatMs;
            }
            return opts;
        }


    // Member Functions

        //- Send our Hello and wait for the hub's; throws WireError on a
        //  timeout or a mismatch (version, schema, case)
        void handshake(const std::chrono::milliseconds timeout)
        {
            namespace pb = ::bedsim::wire::pb;

            controlOut_.Clear();
            ::bedsim::wire::fill_hello
            (
                *controlOut_.mutable_hello(),
                pb::ROLE_FLUID,
                "bedsimFoam",
                caseHash_
            );
            controlOut_.mutable_hello()->add_capabilities("checkpoint");
            controlOut_.mutable_hello()->add_capabilities("pressure_gradient");
            controlOut_.mutable_hello()->add_capabilities("output");
            peer_.send(controlOut_, pb::ROLE_ORCHESTRATOR);

            peer_.receive(in_, timeout);
            if (!in_.has_hello())
            {
                throw ::bedsim::wire::WireError
                (
                    ::bedsim::wire::ErrorKind::Protocol,
                    std::string("bedsimFoam expected the hub's Hello after its"
                        " own, got a '")
                  + ::bedsim::wire::payload_name(in_)
                  + "' message; the hub must answer every Hello with its"
                    " own (docs/protocol.md)"
                );
            }
            ::bedsim::wire::check_hello
            (
                in_.hello(),
                caseHash_,
                ::bedsim::wire::pb::ROLE_ORCHESTRATOR
            );
        }

        //- The envelope for Hello/MeshDescription/Ack/Error (cleared)
        ::bedsim::wire::pb::Envelope& control()
        {
            controlOut_.Clear();
            return controlOut_;
        }

        //- Send control() to a role
        void sendControl(const ::bedsim::wire::pb::Role to)
        {
            peer_.send(controlOut_, to);
        }

        //- The envelope of the per-step answer (payload kept across steps)
        ::bedsim::wire::pb::Envelope& stepOut()
        {
            return stepOut_;
        }

        //- Send stepOut() to the DEM
        void sendStep()
        {
            peer_.send(stepOut_, ::bedsim::wire::pb::ROLE_DEM);
        }

        //- Receive the next message, checked against the cell count.
        //  Throws WireError: Timeout, PeerGone, Malformed, VersionMismatch,
        //  Remote (an Error from the hub or the DEM), ArrayLength, NonFinite
        const ::bedsim::wire::pb::Envelope& receive
        (
            const std::chrono::milliseconds timeout,
            const std::uint64_t cellCount
        )
        {
            peer_.receive(in_, timeout);
            ::bedsim::wire::check_arrays(in_, cellCount);
            return in_;
        }

        //- The last message received
        const ::bedsim::wire::pb::Envelope& last() const
        {
            return in_;
        }

        //- Answer the last message received with an Ack
        void ack(const std::string& what)
        {
            ack(what, [](google::protobuf::Map<std::string, double>&) {});
        }

        //- Answer the last message received with an Ack whose diagnostics
        //  map fill(map) writes (OUTPUT: the series quantities)
        template<class Fill>
        void ack(const std::string& what, const Fill& fill)
        {
            auto& env = control();
            env.mutable_ack()->set_of_sequence(in_.sequence());
            env.mutable_ack()->set_what(what);
            fill(*env.mutable_ack()->mutable_diagnostics());
            const auto to =
                in_.sender() == ::bedsim::wire::pb::ROLE_UNSPECIFIED
              ? ::bedsim::wire::pb::ROLE_ORCHESTRATOR
              : in_.sender();
            sendControl(to);
        }

        //- Report an error to the hub; best effort, never throws (the
        //  connection may be what failed)
        void sendError
        (
            const ::bedsim::wire::pb::Error::Code code,
            const std::string& message
        ) noexcept
        {
            try
            {
                auto& env = control();
                env.mutable_error()->set_code(code);
                env.mutable_error()->set_message(message);
                sendControl(::bedsim::wire::pb::ROLE_ORCHESTRATOR);
            }
            catch (...)
            {}
        }
};


// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

} // End namespace Foam

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

#endif

// ************************************************************************* //
