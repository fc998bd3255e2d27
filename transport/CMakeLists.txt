# transport: the rig's byte-stream interface and its socket backend, used by the host (drivers/) and by the
# simulated rig (sim/) alike, so that neither depends on the other. See README.md.
nacre_add_library(nacre_transport SOURCES transport.cpp socket_transport.cpp PUBLIC_LIBS nacre_base Threads::Threads)
