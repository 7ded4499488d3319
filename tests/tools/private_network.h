// For the tests that run Aravis' fake GigE Vision camera: a private network
// namespace with only the loopback up (no discovery broadcast leaves the
// machine, and no other test's fake camera shares GVCP port 3956), and a check
// that the port is free before a fake camera binds it (the fake camera does
// not say when its bind fails; the driver would then talk to another one).
#pragma once

#include <arpa/inet.h>
#include <fcntl.h>
#include <net/if.h>
#include <netinet/in.h>
#include <sched.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

namespace gonio::test {

namespace detail {

inline bool writeFile(const char* path, const std::string& text) {
  const int fd = ::open(path, O_WRONLY | O_CLOEXEC);
  if (fd < 0) return false;
  const bool ok = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size());
  ::close(fd);
  return ok;
}

// Unprivileged: a user namespace of our own (root inside, mapped to us)
// holding the network namespace. Only works while the process has one thread.
inline bool unshareAsUser() {
  const uid_t uid = ::getuid();
  const gid_t gid = ::getgid();
  if (::unshare(CLONE_NEWUSER | CLONE_NEWNET) != 0) return false;
  writeFile("/proc/self/setgroups", "deny");
  return writeFile("/proc/self/uid_map", "0 " + std::to_string(uid) + " 1") &&
         writeFile("/proc/self/gid_map", "0 " + std::to_string(gid) + " 1");
}

inline bool loopbackUp(std::string* why) {
  const int s = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  ifreq ifr{};
  std::strncpy(ifr.ifr_name, "lo", IFNAMSIZ - 1);
  bool ok = s >= 0 && ::ioctl(s, SIOCGIFFLAGS, &ifr) == 0;
  ifr.ifr_flags |= IFF_UP | IFF_RUNNING;
  ok = ok && ::ioctl(s, SIOCSIFFLAGS, &ifr) == 0;
  if (!ok) *why = std::string("cannot bring the loopback up: ") + std::strerror(errno);
  if (s >= 0) ::close(s);
  return ok;
}

}  // namespace detail

// Moves the calling thread (call it before any other thread starts) into a
// new network namespace with the loopback up. False, with *why, if the
// system does not permit it (neither CAP_SYS_ADMIN nor user namespaces).
inline bool enterPrivateNetwork(std::string* why) {
  if (::unshare(CLONE_NEWNET) != 0 && !detail::unshareAsUser()) {
    *why = std::string("unshare(CLONE_NEWNET) is not permitted here: ") + std::strerror(errno);
    return false;
  }
  return detail::loopbackUp(why);
}

// Whether something holds UDP port 3956 (GVCP) on the IPv4 `address` now.
inline bool gvcpPortTaken(const char* address) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(3956);
  if (::inet_pton(AF_INET, address, &a.sin_addr) != 1) return false;  // a name: not checked
  const int s = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  const bool taken =
      s >= 0 && ::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 && errno == EADDRINUSE;
  if (s >= 0) ::close(s);
  return taken;
}

}  // namespace gonio::test
