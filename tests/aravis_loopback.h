// aravis_loopback.h — whether this machine can serve Aravis' fake GigE Vision camera: it needs a
// loopback interface that is up with 127.0.0.1 (a container without one cannot run the AravisGv
// tests, which then skip saying so; every other failure to start the fake camera fails them).
#pragma once
#include <ifaddrs.h>
#include <net/if.h>
#include <netinet/in.h>

#include <arpa/inet.h>

namespace brdfkit::test {

inline bool loopback_is_up() {
    ifaddrs* all = nullptr;
    if (getifaddrs(&all) != 0) return false;
    bool up = false;
    for (const ifaddrs* a = all; a; a = a->ifa_next)
        if (a->ifa_addr && a->ifa_addr->sa_family == AF_INET && (a->ifa_flags & IFF_UP) &&
            reinterpret_cast<const sockaddr_in*>(a->ifa_addr)->sin_addr.s_addr == htonl(INADDR_LOOPBACK))
            up = true;
    freeifaddrs(all);
    return up;
}

}  // namespace brdfkit::test

// At the top of a test that starts a fake GigE Vision camera.
#define BRDFKIT_REQUIRE_LOOPBACK() \
    if (!::brdfkit::test::loopback_is_up()) GTEST_SKIP() << "no loopback interface with 127.0.0.1 is up"
