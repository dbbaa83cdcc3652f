/*---------------------------------------------------------------------------*\
  bedsim: CFD-DEM heat transfer in beds of super-ellipsoid particles
-------------------------------------------------------------------------------
Description
    The ranks other than the master sleep while the DEM steps.

    Between two coupling steps only the master waits on the hub (in a
    blocking ZeroMQ poll); the other ranks would wait in the master's next
    Pstream::scatter, where Open MPI polls: it spins, or with
    mpi_yield_when_idle it calls sched_yield in a loop, and either way holds a
    core that the DEM's threads want (measured: a sched_yield loop beside the
    DEM's two threads on two cores slowed them 1.4-1.6x,
    docs/performance.md, "The fluid on two ranks"). Here each of the other
    ranks blocks instead in a ZeroMQ PULL socket on the loopback interface,
    which takes no CPU, until the master, having read the hub's next message,
    sends it one empty message; then all meet in the scatter as before.

    The ranks share the master's host (the hub's endpoint is already a local
    one): each binds 127.0.0.1 on a port the system chooses, and the master
    learns the endpoints in a gather at start.

\*---------------------------------------------------------------------------*/

#ifndef bedsim_rankWake_H
#define bedsim_rankWake_H

#include <zmq.h>

#include <cerrno>
#include <stdexcept>
#include <string>
#include <unistd.h>
#include <vector>

namespace Foam
{

class rankWake
{
    void* context_ = nullptr;

    //- The master: a PUSH socket to each other rank; the others: one PULL
    std::vector<void*> sockets_;

    //- The parent process when this rank started (mpirun's daemon)
    pid_t parent_ = ::getppid();

    [[noreturn]] static void fail(const std::string& what)
    {
        throw std::runtime_error
        (
            "bedsimFoam's wake-up sockets between the MPI ranks: " + what
          + ": " + ::zmq_strerror(::zmq_errno())
        );
    }

    void* open(const int type)
    {
        void* s = ::zmq_socket(context_, type);
        if (!s) fail("zmq_socket");
        sockets_.push_back(s);
        const int linger = 0;
        ::zmq_setsockopt(s, ZMQ_LINGER, &linger, sizeof(linger));
        return s;
    }

public:

    //- Collective: every rank constructs it at the same point
    rankWake()
    {
        if (!Pstream::parRun()) return;
        context_ = ::zmq_ctx_new();
        if (!context_) fail("zmq_ctx_new");

        List<string> endpoints(Pstream::nProcs());
        if (!Pstream::master())
        {
            void* s = open(ZMQ_PULL);
            if (::zmq_bind(s, "tcp://127.0.0.1:*") != 0)
            {
                fail("bind tcp://127.0.0.1:*");
            }
            char name[256];
            size_t size = sizeof(name);
            if (::zmq_getsockopt(s, ZMQ_LAST_ENDPOINT, name, &size) != 0)
            {
                fail("ZMQ_LAST_ENDPOINT");
            }
            endpoints[Pstream::myProcNo()] = name;
        }
        Pstream::gatherList(endpoints);
        if (Pstream::master())
        {
            for (label rank = 1; rank < Pstream::nProcs(); ++rank)
            {
                void* s = open(ZMQ_PUSH);
                if (::zmq_connect(s, endpoints[rank].c_str()) != 0)
                {
                    fail("connect to rank " + std::to_string(rank) + " at "
                       + endpoints[rank]);
                }
            }
        }
    }

    rankWake(const rankWake&) = delete;
    rankWake& operator=(const rankWake&) = delete;

    ~rankWake()
    {
        for (void* s : sockets_) ::zmq_close(s);
        if (context_) ::zmq_ctx_term(context_);
    }

    //- The master: let the other ranks go on (each gets one message; a
    //  PUSH queues it until its rank has connected)
    void wake()
    {
        if (!Pstream::master()) return;
        for (void* s : sockets_)
        {
            while (::zmq_send(s, nullptr, 0, 0) < 0)
            {
                if (::zmq_errno() != EINTR) fail("send");
            }
        }
    }

    //- The other ranks: sleep until the master wakes them. Every second it
    //  looks whether its parent is still there: a rank whose mpirun has gone
    //  (killed with the job) does not sleep on forever.
    void wait()
    {
        if (!Pstream::parRun() || Pstream::master()) return;
        zmq_pollitem_t item{sockets_.front(), 0, ZMQ_POLLIN, 0};
        while (true)
        {
            const int n = ::zmq_poll(&item, 1, 1000);
            if (n < 0)
            {
                if (::zmq_errno() == EINTR) continue;
                fail("poll");
            }
            if (n > 0)
            {
                char byte;
                if (::zmq_recv(sockets_.front(), &byte, 1, ZMQ_DONTWAIT) >= 0)
                {
                    return;
                }
                if (::zmq_errno() != EAGAIN && ::zmq_errno() != EINTR)
                {
                    fail("recv");
                }
                continue;
            }
            if (::getppid() != parent_)
            {
                throw std::runtime_error
                (
                    "bedsimFoam rank " + std::to_string(Pstream::myProcNo())
                  + ": its parent process (mpirun's) has gone while it"
                    " waited for the master"
                );
            }
        }
    }
};

} // End namespace Foam

#endif
