#include "gonio/bus/can/socketcan.h"

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <ctime>

#include "gonio/base/clock.h"

namespace gonio::bus::can {
namespace {

timespec toTimespec(std::int64_t ns) {
  return timespec{static_cast<time_t>(ns / 1000000000), static_cast<long>(ns % 1000000000)};
}

// Error classes we want to see. Bus errors, protocol violations and missing
// acks are left out: on a bench with no other node they arrive per frame.
constexpr can_err_mask_t kErrMask =
    CAN_ERR_TX_TIMEOUT | CAN_ERR_CRTL | CAN_ERR_BUSOFF | CAN_ERR_RESTARTED;

}  // namespace

std::string SocketCanConfig::validate() const {
  std::string err;
  auto add = [&](const std::string& s) { err += (err.empty() ? "" : "; ") + s; };
  if (interface.empty() || interface.size() >= IFNAMSIZ)
    add("interface \"" + interface + "\" must be 1.." + std::to_string(IFNAMSIZ - 1) +
        " characters");
  const std::uint32_t max_id = rx_extended ? kMaxExtendedId : kMaxStandardId;
  for (std::uint32_t id : rx_ids)
    if (id > max_id) add("receive id " + std::to_string(id) + " does not fit the id width");
  if (rx_ids.size() > 64) add("more than 64 receive ids");
  if (retry_budget_us < 0 || retry_budget_us > 5000)
    add("retry_budget_us is " + std::to_string(retry_budget_us) + ", must be 0..5000");
  if (max_retries < 0 || max_retries > 100)
    add("max_retries is " + std::to_string(max_retries) + ", must be 0..100");
  if (probe_interval_ms < 1 || probe_interval_ms > 60000)
    add("probe_interval_ms is " + std::to_string(probe_interval_ms) + ", must be 1..60000");
  if (sndbuf_bytes < 0) add("sndbuf_bytes is negative (0 = kernel default)");
  return err;
}

std::unique_ptr<SocketCanTransport> SocketCanTransport::open(const SocketCanConfig& config,
                                                             std::string* error) {
  const std::string invalid = config.validate();
  if (!invalid.empty()) {
    if (error) *error = "socketcan: " + invalid;
    return nullptr;
  }
  std::unique_ptr<SocketCanTransport> t(new SocketCanTransport(config));
  if (!t->openSocket(error)) return nullptr;
  return t;
}

SocketCanTransport::~SocketCanTransport() { closeSocket(); }

void SocketCanTransport::closeSocket() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

bool SocketCanTransport::openSocket(std::string* error) {
  auto fail = [&](const std::string& what) {
    if (error) *error = "socketcan " + config_.interface + ": " + what;
    closeSocket();
    return false;
  };
  fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd_ < 0) {
    return fail(std::string("cannot create a CAN socket (") + std::strerror(errno) +
                "); does this kernel have CAN (modprobe can-raw)?");
  }
  ifindex_ = if_nametoindex(config_.interface.c_str());
  if (ifindex_ == 0) return fail("no such interface (ip link show " + config_.interface + ")");

  can_err_mask_t mask = kErrMask;
  if (setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &mask, sizeof mask) != 0)
    return fail(std::string("CAN_RAW_ERR_FILTER: ") + std::strerror(errno));
  std::vector<can_filter> filters;
  for (std::uint32_t id : config_.rx_ids) {
    can_filter f{};
    f.can_id = config_.rx_extended ? (id | CAN_EFF_FLAG) : id;
    // Exact id, exact width, data frames only.
    f.can_mask = (config_.rx_extended ? CAN_EFF_MASK : CAN_SFF_MASK) | CAN_EFF_FLAG | CAN_RTR_FLAG;
    filters.push_back(f);
  }
  if (setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, filters.empty() ? nullptr : filters.data(),
                 static_cast<socklen_t>(filters.size() * sizeof(can_filter))) != 0)
    return fail(std::string("CAN_RAW_FILTER: ") + std::strerror(errno));
  const int one = 1;
  if (setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one) != 0)
    return fail(std::string("SO_TIMESTAMPNS: ") + std::strerror(errno));
  setsockopt(fd_, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one);  // best effort: only a counter
  if (config_.sndbuf_bytes > 0 && setsockopt(fd_, SOL_SOCKET, SO_SNDBUF, &config_.sndbuf_bytes,
                                             sizeof config_.sndbuf_bytes) != 0)
    return fail(std::string("SO_SNDBUF: ") + std::strerror(errno));

  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(ifindex_);
  if (bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0)
    return fail(std::string("bind: ") + std::strerror(errno));

  need_reopen_ = false;
  state_ = BusState::kActive;
  applyFlags(interfaceFlags());
  next_probe_ns_ = base::monotonicNs() + std::int64_t{config_.probe_interval_ms} * 1000000;
  return true;
}

SocketCanTransport::Flags SocketCanTransport::interfaceFlags() const {
  ifreq ifr{};
  std::strncpy(ifr.ifr_name, config_.interface.c_str(), IFNAMSIZ - 1);
  if (fd_ < 0 || ioctl(fd_, SIOCGIFFLAGS, &ifr) != 0) return Flags::kUnknown;
  if (!(ifr.ifr_flags & IFF_UP)) return Flags::kDown;
  return (ifr.ifr_flags & IFF_RUNNING) ? Flags::kRunning : Flags::kNoCarrier;
}

void SocketCanTransport::enterDown(const std::string& why, bool reopen) {
  state_ = BusState::kDown;
  error_ = why;
  if (reopen) {
    need_reopen_ = true;
    closeSocket();
  }
  next_probe_ns_ = base::monotonicNs() + std::int64_t{config_.probe_interval_ms} * 1000000;
}

void SocketCanTransport::probe(std::int64_t now_ns) {
  next_probe_ns_ = now_ns + std::int64_t{config_.probe_interval_ms} * 1000000;
  // Re-open when the socket is gone or the name now points at a new device.
  if (fd_ < 0 || need_reopen_ || if_nametoindex(config_.interface.c_str()) != ifindex_) {
    const std::uint64_t drops_so_far = counters_.rx_overflows;
    closeSocket();
    std::string why;
    if (!openSocket(&why)) {
      state_ = BusState::kDown;
      need_reopen_ = true;
      error_ = why;
      next_probe_ns_ = now_ns + std::int64_t{config_.probe_interval_ms} * 1000000;
      return;
    }
    rx_ovfl_base_ = drops_so_far;
    ++counters_.reopens;
    return;  // openSocket() set the state from the flags
  }
  applyFlags(interfaceFlags());
}

void SocketCanTransport::applyFlags(Flags flags) {
  switch (flags) {
    case Flags::kUnknown:
      break;
    case Flags::kDown:
      state_ = BusState::kDown;
      error_ = "interface " + config_.interface + " is down";
      break;
    case Flags::kNoCarrier:
      // Up without carrier: the CAN controller is bus-off or stopped. Counted
      // as a bus-off event only if no error frame announced it.
      if (state_ != BusState::kBusOff) ++counters_.bus_off_events;
      state_ = BusState::kBusOff;
      error_ = "interface " + config_.interface + " has no carrier (bus-off or stopped)";
      break;
    case Flags::kRunning:
      if (state_ == BusState::kDown || state_ == BusState::kBusOff) state_ = BusState::kActive;
      break;
  }
}

WriteResult SocketCanTransport::write(const CanFrame& frame) {
  std::int64_t now = base::monotonicNs();
  // Also while active: a controller can lose its carrier without an error
  // frame reaching us (the daemon may not drain receive() in time), and a
  // carrier-less interface swallows frames silently.
  if (now >= next_probe_ns_) probe(now);
  if (state_ == BusState::kDown || state_ == BusState::kBusOff) {
    ++counters_.frames_dropped;
    return WriteResult::kDropped;
  }
  can_frame cf{};
  cf.can_id =
      frame.extended ? ((frame.id & CAN_EFF_MASK) | CAN_EFF_FLAG) : (frame.id & CAN_SFF_MASK);
  cf.len = std::min<std::uint8_t>(frame.dlc, 8);
  std::memcpy(cf.data, frame.data.data(), cf.len);

  const std::int64_t deadline = now + std::int64_t{config_.retry_budget_us} * 1000;
  for (int attempt = 0;; ++attempt) {
    const ssize_t n = ::write(fd_, &cf, sizeof cf);
    if (n == static_cast<ssize_t>(sizeof cf)) {
      no_wait_until_ns_ = 0;
      ++counters_.frames_written;
      return WriteResult::kOk;
    }
    const int e = n < 0 ? errno : EIO;
    if (e == EINTR) continue;
    if (e == EAGAIN || e == ENOBUFS) {
      now = base::monotonicNs();
      const std::int64_t left = deadline - now;
      // After a drop, frames written right behind it (the rest of a publish,
      // other axes) try once without waiting: the budget bounds the caller's
      // stall per burst, not per frame.
      const bool may_wait = now >= no_wait_until_ns_;
      if (may_wait && attempt < config_.max_retries && left > 0) {
        ++counters_.write_retries;
        if (e == EAGAIN) {
          // Socket send buffer full: it drains as frames leave; wait for that.
          pollfd p{fd_, POLLOUT, 0};
          const timespec ts = toTimespec(left);
          ppoll(&p, 1, &ts, nullptr);
        } else {
          // Interface queue full: it drains at bus speed and no descriptor
          // signals that, so wait a share of the remaining budget.
          const timespec ts = toTimespec(left / (config_.max_retries - attempt));
          ppoll(nullptr, 0, &ts, nullptr);
        }
        continue;
      }
      error_ = std::string("transmit queue full (") + std::strerror(e) + "), frame dropped";
      no_wait_until_ns_ = now + std::int64_t{config_.retry_budget_us} * 1000;
      ++counters_.frames_dropped;
      return WriteResult::kDropped;
    }
    if (e == ENETDOWN) {
      // May be a stale socket error from an earlier down: retry once if the
      // interface is in fact running again.
      if (attempt == 0 && interfaceFlags() == Flags::kRunning) continue;
      enterDown("interface " + config_.interface + " is down", false);
      ++counters_.frames_dropped;
      return WriteResult::kDropped;
    }
    if (e == ENODEV || e == ENXIO) {
      enterDown("interface " + config_.interface + " disappeared (" + std::strerror(e) + ")", true);
      ++counters_.frames_dropped;
      return WriteResult::kDropped;
    }
    error_ = std::string("write: ") + std::strerror(e);
    ++counters_.write_errors;
    return WriteResult::kError;
  }
}

void SocketCanTransport::handleErrorFrame(std::uint32_t can_id, const std::uint8_t* data,
                                          std::int64_t now_ns) {
  ++counters_.error_frames;
  if (can_id & CAN_ERR_BUSOFF) {
    if (state_ != BusState::kBusOff) ++counters_.bus_off_events;
    state_ = BusState::kBusOff;
    error_ = "controller " + config_.interface + " is bus-off";
    next_probe_ns_ = now_ns + std::int64_t{config_.probe_interval_ms} * 1000000;
    return;
  }
  if (can_id & CAN_ERR_RESTARTED) {
    state_ = BusState::kActive;
    return;
  }
  if ((can_id & CAN_ERR_CRTL) && state_ != BusState::kBusOff && state_ != BusState::kDown) {
    const std::uint8_t c = data[1];
    if (c & (CAN_ERR_CRTL_TX_PASSIVE | CAN_ERR_CRTL_RX_PASSIVE))
      state_ = BusState::kErrorPassive;
    else if (c & (CAN_ERR_CRTL_TX_WARNING | CAN_ERR_CRTL_RX_WARNING))
      state_ = BusState::kErrorWarning;
    else if (c & CAN_ERR_CRTL_ACTIVE)
      state_ = BusState::kActive;
  }
}

std::optional<ReceivedCanFrame> SocketCanTransport::receive() {
  const std::int64_t now = base::monotonicNs();
  if ((state_ == BusState::kDown || state_ == BusState::kBusOff) && now >= next_probe_ns_)
    probe(now);
  if (fd_ < 0) return std::nullopt;
  // Bounded: at most this many error frames are consumed per call, so a
  // flooding bus cannot keep the event loop here.
  for (int i = 0; i < 64; ++i) {
    can_frame cf{};
    iovec iov{&cf, sizeof cf};
    alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(std::uint32_t))];
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control;
    msg.msg_controllen = sizeof control;
    const ssize_t n = recvmsg(fd_, &msg, MSG_DONTWAIT);
    if (n < 0) {
      const int e = errno;
      if (e == EINTR) continue;
      if (e == EAGAIN) return std::nullopt;
      if (e == ENETDOWN) {
        if (interfaceFlags() != Flags::kRunning)
          enterDown("interface " + config_.interface + " is down", false);
        continue;  // a stale socket error of an earlier down: read on
      }
      if (e == ENODEV || e == ENXIO)
        enterDown("interface " + config_.interface + " disappeared", true);
      else
        error_ = std::string("recvmsg: ") + std::strerror(e);
      return std::nullopt;
    }
    if (n != static_cast<ssize_t>(sizeof cf)) continue;  // not a classic CAN frame
    ReceivedCanFrame rx;
    for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c; c = CMSG_NXTHDR(&msg, c)) {
      if (c->cmsg_level != SOL_SOCKET) continue;
      if (c->cmsg_type == SCM_TIMESTAMPNS) {
        timespec ts;
        std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
        rx.t_rx_wall_ns = std::int64_t{ts.tv_sec} * 1000000000 + ts.tv_nsec;
        rx.kernel_timestamp = true;
      } else if (c->cmsg_type == SO_RXQ_OVFL) {
        std::uint32_t drops;
        std::memcpy(&drops, CMSG_DATA(c), sizeof drops);
        counters_.rx_overflows = rx_ovfl_base_ + drops;
      }
    }
    if (cf.can_id & CAN_ERR_FLAG) {
      handleErrorFrame(cf.can_id & CAN_ERR_MASK, cf.data, now);
      continue;
    }
    if (cf.can_id & CAN_RTR_FLAG) continue;
    if (!rx.kernel_timestamp) rx.t_rx_wall_ns = base::realtimeNs();
    rx.frame.extended = (cf.can_id & CAN_EFF_FLAG) != 0;
    rx.frame.id = cf.can_id & (rx.frame.extended ? CAN_EFF_MASK : CAN_SFF_MASK);
    rx.frame.dlc = std::min<std::uint8_t>(cf.len, 8);
    std::memcpy(rx.frame.data.data(), cf.data, rx.frame.dlc);
    ++counters_.frames_received;
    return rx;
  }
  return std::nullopt;
}

}  // namespace gonio::bus::can
