#include "gonio/bus/modbus/modbus_server.h"

#include <arpa/inet.h>
#include <modbus.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <cerrno>
#include <cstring>
#include <deque>
#include <mutex>
#include <thread>

#include "gonio/base/clock.h"
#include "gonio/bus/modbus/request.h"

namespace gonio::bus::modbus {
namespace {

std::string errnoText(const std::string& what) { return what + ": " + std::strerror(errno); }

// One axis' latest measurement behind a seqlock (Boehm, "Can seqlocks get
// along with programming language memory models?", 2012): the writer never
// waits for readers; a reader retries while a write is in progress. The data
// are relaxed atomics so there is no data race to speak of.
class AxisSlot {
 public:
  void store(const Measurement& m) {
    std::uint32_t s = seq_.load(std::memory_order_relaxed);
    // Writers of one axis exclude each other (documented: one writer per axis).
    while ((s & 1u) != 0 || !seq_.compare_exchange_weak(s, s + 1, std::memory_order_relaxed)) {
      s = seq_.load(std::memory_order_relaxed);
    }
    std::atomic_thread_fence(std::memory_order_release);
    const std::int64_t t_update =
        (m.t_capture_mono_ns == 0 && m.t_result_mono_ns == 0) ? base::monotonicNs() : 0;
    const auto u = [](std::int64_t v) { return static_cast<std::uint64_t>(v); };
    w_[0].store(m.sequence, std::memory_order_relaxed);
    w_[1].store(std::uint64_t{m.counter} | (std::uint64_t{m.points} << 32) |
                    (std::uint64_t{m.status} << 48),
                std::memory_order_relaxed);
    w_[2].store(u(m.t_capture_mono_ns), std::memory_order_relaxed);
    w_[3].store(u(m.t_capture_wall_ns), std::memory_order_relaxed);
    w_[4].store(u(m.t_result_mono_ns), std::memory_order_relaxed);
    w_[5].store(std::bit_cast<std::uint64_t>(m.angle_deg), std::memory_order_relaxed);
    w_[6].store(std::bit_cast<std::uint64_t>(m.rate_deg_s), std::memory_order_relaxed);
    w_[7].store(std::bit_cast<std::uint64_t>(m.sigma_deg), std::memory_order_relaxed);
    w_[8].store((m.valid ? 1u : 0u) | 2u | (m.rate_valid ? 4u : 0u), std::memory_order_relaxed);
    w_[9].store(u(t_update), std::memory_order_relaxed);
    w_[10].store(std::bit_cast<std::uint64_t>(m.rate_sigma_deg_s), std::memory_order_relaxed);
    seq_.store(s + 2, std::memory_order_release);
  }

  // Fills a->m, a->has_measurement, a->t_update_mono_ns.
  void load(int axis, AxisSnapshot* a) const {
    std::array<std::uint64_t, kWords> w{};
    for (int spins = 0;; ++spins) {
      const std::uint32_t s1 = seq_.load(std::memory_order_acquire);
      if ((s1 & 1u) == 0) {
        for (int i = 0; i < kWords; ++i) w[i] = w_[i].load(std::memory_order_relaxed);
        std::atomic_thread_fence(std::memory_order_acquire);
        if (seq_.load(std::memory_order_relaxed) == s1) break;
      }
      if (spins > 64) std::this_thread::yield();  // the writer was preempted mid-write
    }
    Measurement& m = a->m;
    m = Measurement{};
    m.axis = axis;
    m.sequence = w[0];
    m.counter = static_cast<std::uint32_t>(w[1]);
    m.points = static_cast<std::uint16_t>(w[1] >> 32);
    m.status = static_cast<std::uint16_t>(w[1] >> 48);
    m.t_capture_mono_ns = static_cast<std::int64_t>(w[2]);
    m.t_capture_wall_ns = static_cast<std::int64_t>(w[3]);
    m.t_result_mono_ns = static_cast<std::int64_t>(w[4]);
    m.angle_deg = std::bit_cast<double>(w[5]);
    m.rate_deg_s = std::bit_cast<double>(w[6]);
    m.sigma_deg = std::bit_cast<double>(w[7]);
    m.valid = (w[8] & 1u) != 0;
    a->has_measurement = (w[8] & 2u) != 0;
    m.rate_valid = (w[8] & 4u) != 0;
    a->t_update_mono_ns = static_cast<std::int64_t>(w[9]);
    m.rate_sigma_deg_s = std::bit_cast<double>(w[10]);
  }

 private:
  static constexpr int kWords = 11;
  std::atomic<std::uint32_t> seq_{0};
  std::array<std::atomic<std::uint64_t>, kWords> w_{};
};

// A TCP client and its receive buffer: two maximal ADUs, so one complete
// request always fits behind a partial one.
struct Client {
  int fd = -1;
  std::array<std::uint8_t, 2 * MODBUS_TCP_MAX_ADU_LENGTH> buf{};
  std::size_t len = 0;
  std::int64_t last_request_ns = 0;   // last complete request (or connect)
  std::int64_t partial_since_ns = 0;  // 0: no partial request buffered
  bool dead = false;
};

constexpr std::int64_t kEvictIdleNs = 1'000'000'000;  // 1 s silent: may give its place

constexpr int kTcpBacklog = 64;
constexpr int kClientSndBufBytes = 64 * 1024;  // a client that leaves this unread is dropped
constexpr int kRtuReopenMs = 1000;

}  // namespace

WordOrder ModbusServerConfig::wordOrder() const {
  return word_order == "CDAB" ? WordOrder::kLowFirst : WordOrder::kHighFirst;
}

struct ModbusServer::Impl {
  explicit Impl(ModbusServerConfig c) : config(std::move(c)) {}

  ModbusServerConfig config;
  WordOrder order = WordOrder::kHighFirst;
  int num_axes = 0;
  std::unique_ptr<AxisSlot[]> slots;  // num_axes, written by update()

  mutable std::mutex settings_mu;  // settings, commands_accepted
  std::vector<AxisSettings> settings;
  std::vector<std::uint16_t> commands_accepted;

  std::mutex cmd_mu;
  std::deque<ModbusCommand> commands;  // bounded by kCommandQueueDepth
  int cmd_fd = -1;

  mutable std::mutex stats_mu;
  ModbusServerStats st;
  std::atomic<std::uint64_t> updates_ignored{0};

  mutable std::mutex err_mu;
  std::string err;

  int wake_fd = -1;
  std::atomic<bool> stopping{false};
  std::thread thread;
  bool running = false;

  modbus_t* ctx = nullptr;
  modbus_mapping_t* map = nullptr;
  int listen_fd = -1;
  std::atomic<int> bound_port{0};
  bool rtu_open = false;

  void setError(std::string e) {
    std::lock_guard<std::mutex> l(err_mu);
    err = std::move(e);
  }
  template <class F>
  void stat(F f) {
    std::lock_guard<std::mutex> l(stats_mu);
    f(st);
  }

  // Refreshes both register tables from the slots (read time: the age).
  void refreshImage() {
    const std::int64_t now = base::monotonicNs();
    std::vector<AxisSnapshot> snaps(static_cast<std::size_t>(num_axes));
    {
      std::lock_guard<std::mutex> l(settings_mu);
      for (int i = 0; i < num_axes; ++i) {
        snaps[i].settings = settings[i];
        snaps[i].commands_accepted = commands_accepted[i];
      }
    }
    for (int i = 0; i < num_axes; ++i) {
      slots[i].load(i, &snaps[i]);
      std::uint16_t* block = map->tab_input_registers + i * reg::kStride;
      encodeAxisBlock(snaps[i], i, now, config.stale_timeout_ms, order, block);
      std::memcpy(map->tab_registers + i * reg::kStride, block,
                  reg::kStride * sizeof(std::uint16_t));
    }
  }

  // Queues the commands of one request, all or none, and reflects them in
  // the settings registers first, so a setAxisSettings() by the daemon after
  // it took the commands is never overwritten. Only this thread enqueues, so
  // the room checked first can only grow before the push.
  bool enqueue(const std::vector<ModbusCommand>& cmds) {
    {
      std::lock_guard<std::mutex> l(cmd_mu);
      if (commands.size() + cmds.size() > kCommandQueueDepth) return false;
    }
    {
      std::lock_guard<std::mutex> l(settings_mu);
      for (const ModbusCommand& c : cmds) {
        AxisSettings& s = settings[c.axis];
        if (c.kind == CommandKind::kSetTareOffset) s.tare_offset_deg = c.value;
        if (c.kind == CommandKind::kSetDirection) s.direction = c.value < 0 ? -1 : 1;
        if (c.kind == CommandKind::kSetEnabled) s.enabled = c.value != 0;
        ++commands_accepted[c.axis];
      }
    }
    std::lock_guard<std::mutex> l(cmd_mu);
    commands.insert(commands.end(), cmds.begin(), cmds.end());
    const std::uint64_t one = 1;
    [[maybe_unused]] ssize_t n = ::write(cmd_fd, &one, sizeof one);
    return true;
  }

  // Answers one request held in adu[0..adu_len) (a zeroed buffer of the
  // backend's maximal ADU length). False when the answer could not be sent.
  bool handle(const std::uint8_t* adu, int adu_len, int header_len, int checksum_len,
              bool broadcast) {
    PduCheck c = checkPdu(adu + header_len, adu_len - header_len - checksum_len, num_axes, order);
    if (c.exception == 0 && !c.commands.empty() && !enqueue(c.commands)) {
      c.exception = kExServerBusy;
      stat([](ModbusServerStats& s) { ++s.commands_refused_busy; });
    }
    stat([&](ModbusServerStats& s) {
      ++s.requests;
      if (c.exception != 0) ++s.exceptions;
      s.commands += c.exception == 0 ? c.commands.size() : 0;
    });
    if (broadcast) {  // RTU broadcast: writes apply, nothing is answered
      return true;
    }
    if (c.exception != 0)
      return modbus_reply_exception(ctx, adu, static_cast<unsigned>(c.exception)) >= 0;
    if (c.reads) refreshImage();
    return modbus_reply(ctx, adu, adu_len, map) >= 0;
  }

  // ---- TCP ----

  bool openTcp() {
    listen_fd = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (listen_fd < 0) return setError(errnoText("modbus tcp socket")), false;
    const int yes = 1;
    setsockopt(listen_fd, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(config.tcp_port));
    inet_pton(AF_INET, config.tcp_address.c_str(), &a.sin_addr);
    const std::string where = config.tcp_address + ":" + std::to_string(config.tcp_port);
    if (::bind(listen_fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      setError(errnoText("modbus tcp cannot listen on " + where) +
               (errno == EACCES ? " (ports below 1024 need root or CAP_NET_BIND_SERVICE)" : ""));
      return false;
    }
    if (::listen(listen_fd, kTcpBacklog) != 0) {
      setError(errnoText("modbus tcp listen " + where));
      return false;
    }
    socklen_t len = sizeof a;
    getsockname(listen_fd, reinterpret_cast<sockaddr*>(&a), &len);
    bound_port = ntohs(a.sin_port);
    ctx = modbus_new_tcp(config.tcp_address.c_str(), bound_port);  // backend only, never connected
    if (ctx == nullptr) return setError(errnoText("modbus_new_tcp")), false;
    return true;
  }

  // At max_clients, the client silent longest gives its place to a new
  // one, if it has been silent for kEvictIdleNs: idle connections cannot
  // lock a poller out (they would only be closed at idle_timeout_ms).
  bool evictLongestIdle(std::vector<Client>& clients, std::int64_t now) {
    Client* idlest = nullptr;
    for (Client& c : clients)
      if (!c.dead && c.partial_since_ns == 0 &&
          (idlest == nullptr || c.last_request_ns < idlest->last_request_ns))
        idlest = &c;
    if (idlest == nullptr || now - idlest->last_request_ns < kEvictIdleNs) return false;
    idlest->dead = true;
    stat([](ModbusServerStats& s) { ++s.clients_evicted; });
    return true;
  }

  void acceptAll(std::vector<Client>& clients, std::int64_t now) {
    for (int i = 0; i < kTcpBacklog; ++i) {
      const int fd = ::accept4(listen_fd, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
      if (fd < 0) return;  // EAGAIN, or an aborted connection
      const auto live =
          std::count_if(clients.begin(), clients.end(), [](const Client& c) { return !c.dead; });
      if (live >= config.max_clients && !evictLongestIdle(clients, now)) {
        ::close(fd);
        stat([](ModbusServerStats& s) { ++s.connections_refused; });
        continue;
      }
      const int yes = 1, sndbuf = kClientSndBufBytes;
      setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &yes, sizeof yes);
      setsockopt(fd, SOL_SOCKET, SO_SNDBUF, &sndbuf, sizeof sndbuf);
      Client c;
      c.fd = fd;
      c.last_request_ns = now;
      clients.push_back(c);
      stat([](ModbusServerStats& s) { ++s.connections_accepted; });
    }
  }

  void drop(Client& c) {
    c.dead = true;
    stat([](ModbusServerStats& s) { ++s.clients_dropped; });
  }

  void serviceClient(Client& c, std::int64_t now) {
    const ssize_t n = ::recv(c.fd, c.buf.data() + c.len, c.buf.size() - c.len, 0);
    if (n == 0) {
      c.dead = true;  // orderly close by the client
      return;
    }
    if (n < 0) {
      if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) c.dead = true;
      return;
    }
    c.len += static_cast<std::size_t>(n);
    std::size_t pos = 0;
    bool completed = false;
    while (c.len - pos >= 7) {  // MBAP header: tid(2) protocol(2) length(2) unit(1)
      const std::uint8_t* h = c.buf.data() + pos;
      const int protocol = (h[2] << 8) | h[3];
      const int length = (h[4] << 8) | h[5];  // unit id + PDU
      if (protocol != 0 || length < 2 || length > MODBUS_TCP_MAX_ADU_LENGTH - 6) {
        drop(c);  // not Modbus/TCP: the stream cannot be resynchronised
        return;
      }
      const std::size_t total = 6 + static_cast<std::size_t>(length);
      if (c.len - pos < total) break;
      std::array<std::uint8_t, MODBUS_TCP_MAX_ADU_LENGTH> adu{};
      std::memcpy(adu.data(), h, total);
      modbus_set_socket(ctx, c.fd);
      if (!handle(adu.data(), static_cast<int>(total), 7, 0, false)) {
        drop(c);  // its socket buffer is full (it does not read) or it is gone
        return;
      }
      pos += total;
      completed = true;
      c.last_request_ns = now;
    }
    std::memmove(c.buf.data(), c.buf.data() + pos, c.len - pos);
    c.len -= pos;
    if (c.len == 0)
      c.partial_since_ns = 0;
    else if (completed || c.partial_since_ns == 0)
      c.partial_since_ns = now;
  }

  void runTcp() {
    std::vector<Client> clients;
    std::vector<pollfd> pfds;
    const std::int64_t request_ns = std::int64_t{config.request_timeout_ms} * 1000000;
    const std::int64_t idle_ns = std::int64_t{config.idle_timeout_ms} * 1000000;
    while (!stopping.load()) {
      std::int64_t now = base::monotonicNs();
      std::int64_t next = now + 1000000000;  // wake at least once a second
      for (const Client& c : clients) {
        if (c.partial_since_ns != 0) next = std::min(next, c.partial_since_ns + request_ns);
        if (idle_ns > 0) next = std::min(next, c.last_request_ns + idle_ns);
      }
      pfds.clear();
      pfds.push_back({wake_fd, POLLIN, 0});
      pfds.push_back({listen_fd, POLLIN, 0});
      for (const Client& c : clients) pfds.push_back({c.fd, POLLIN, 0});
      const int timeout_ms =
          static_cast<int>(std::max<std::int64_t>(0, (next - now + 999999) / 1000000));
      const int rc = ::poll(pfds.data(), pfds.size(), timeout_ms);
      if (rc < 0 && errno != EINTR) {
        setError(errnoText("modbus tcp poll"));
        break;
      }
      if (stopping.load()) break;
      now = base::monotonicNs();
      for (std::size_t i = 0; i < clients.size(); ++i)
        if (pfds[i + 2].revents != 0) serviceClient(clients[i], now);
      if (pfds[1].revents & POLLIN) acceptAll(clients, now);
      for (Client& c : clients) {
        if (c.dead) continue;
        if (c.partial_since_ns != 0 && now - c.partial_since_ns >= request_ns) {
          drop(c);
        } else if (idle_ns > 0 && now - c.last_request_ns >= idle_ns) {
          c.dead = true;
          stat([](ModbusServerStats& s) { ++s.clients_idle_closed; });
        }
      }
      for (Client& c : clients)
        if (c.dead) ::close(c.fd);
      std::erase_if(clients, [](const Client& c) { return c.dead; });
      stat([&](ModbusServerStats& s) { s.clients = static_cast<int>(clients.size()); });
    }
    for (Client& c : clients) ::close(c.fd);
    stat([](ModbusServerStats& s) { s.clients = 0; });
  }

  // ---- RTU ----

  bool openRtu() {
    if (ctx == nullptr) {
      ctx = modbus_new_rtu(config.rtu_device.c_str(), config.rtu_baud, config.rtu_parity,
                           config.rtu_data_bits, config.rtu_stop_bits);
      if (ctx == nullptr) return setError(errnoText("modbus rtu " + config.rtu_device)), false;
      modbus_set_slave(ctx, config.unit_id);
      // A request interrupted for 100 ms is abandoned (at 1200 baud a byte takes 9 ms).
      modbus_set_byte_timeout(ctx, 0, 100000);
      // Only used to skip another slave's answer to a request not for us.
      modbus_set_response_timeout(ctx, 0, 200000);
      modbus_set_error_recovery(ctx, MODBUS_ERROR_RECOVERY_PROTOCOL);
    }
    if (modbus_connect(ctx) != 0) {
      setError(errnoText("modbus rtu cannot open " + config.rtu_device));
      return false;
    }
    rtu_open = true;
    setError({});
    return true;
  }

  // Waits on the wake fd only; true when stopping.
  bool waitStop(int timeout_ms) {
    pollfd p{wake_fd, POLLIN, 0};
    ::poll(&p, 1, timeout_ms);
    return stopping.load();
  }

  void runRtu() {
    std::array<std::uint8_t, MODBUS_RTU_MAX_ADU_LENGTH> req{};
    while (!stopping.load()) {
      if (!rtu_open && !openRtu()) {
        if (waitStop(kRtuReopenMs)) break;
        continue;
      }
      pollfd p[2] = {{wake_fd, POLLIN, 0}, {modbus_get_socket(ctx), POLLIN, 0}};
      if (::poll(p, 2, -1) < 0 && errno != EINTR) {
        setError(errnoText("modbus rtu poll"));
        break;
      }
      if (stopping.load()) break;
      if (p[1].revents & (POLLERR | POLLHUP | POLLNVAL)) {
        setError("modbus rtu lost " + config.rtu_device + "; reopening");
        modbus_close(ctx);
        rtu_open = false;
        if (waitStop(kRtuReopenMs)) break;
        continue;
      }
      if (!(p[1].revents & POLLIN)) continue;
      req.fill(0);
      const int rc = modbus_receive(ctx, req.data());
      if (rc > 0) {
        handle(req.data(), rc, 1, 2, req[0] == MODBUS_BROADCAST_ADDRESS);
      } else if (rc < 0) {
        stat([](ModbusServerStats& s) { ++s.rtu_frame_errors; });
        if (errno == EBADF || errno == EIO || errno == ENXIO) {
          modbus_close(ctx);
          rtu_open = false;
        } else {
          modbus_flush(ctx);
        }
      }
      if (rc == 0) {
        // A request for another slave: libmodbus now takes the next frame as
        // that slave's answer and drops it. Consume it here, within the
        // response timeout, so that a silent or absent slave does not cost
        // us the master's next request to this unit.
        req.fill(0);
        modbus_receive(ctx, req.data());
      }
    }
  }
};

ModbusServer::ModbusServer(ModbusServerConfig config)
    : impl_(std::make_unique<Impl>(std::move(config))) {
  Impl& d = *impl_;
  d.num_axes = std::clamp(d.config.num_axes, 1, 16);
  d.slots = std::make_unique<AxisSlot[]>(static_cast<std::size_t>(d.num_axes));
  d.settings.assign(static_cast<std::size_t>(d.num_axes), AxisSettings{});
  d.commands_accepted.assign(static_cast<std::size_t>(d.num_axes), 0);
  d.cmd_fd = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  d.wake_fd = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
}

ModbusServer::~ModbusServer() {
  stop();
  if (impl_->cmd_fd >= 0) ::close(impl_->cmd_fd);
  if (impl_->wake_fd >= 0) ::close(impl_->wake_fd);
}

bool ModbusServer::start() {
  Impl& d = *impl_;
  if (d.running) return true;
  if (std::string why = d.config.validate(); !why.empty()) return d.setError(why), false;
  if (d.cmd_fd < 0 || d.wake_fd < 0) return d.setError(errnoText("modbus eventfd")), false;
  d.order = d.config.wordOrder();
  const int nb = d.num_axes * reg::kStride;
  d.map = modbus_mapping_new_start_address(0, 0, 0, 0, 0, nb, 0, nb);
  if (d.map == nullptr) return d.setError("modbus: out of memory for the register map"), false;
  const bool tcp = d.config.transport == "tcp";
  if (!(tcp ? d.openTcp() : d.openRtu())) {
    stop();
    return false;
  }
  d.stopping = false;
  d.running = true;
  d.thread = std::thread([&d, tcp] { tcp ? d.runTcp() : d.runRtu(); });
  return true;
}

void ModbusServer::stop() {
  Impl& d = *impl_;
  if (d.running) {
    d.stopping = true;
    const std::uint64_t one = 1;
    [[maybe_unused]] ssize_t n = ::write(d.wake_fd, &one, sizeof one);
    d.thread.join();
    d.running = false;
    std::uint64_t v;
    [[maybe_unused]] ssize_t m = ::read(d.wake_fd, &v, sizeof v);
  }
  if (d.listen_fd >= 0) ::close(d.listen_fd);
  d.listen_fd = -1;
  if (d.ctx != nullptr) {
    if (d.rtu_open) modbus_close(d.ctx);
    modbus_free(d.ctx);
  }
  d.ctx = nullptr;
  d.rtu_open = false;
  if (d.map != nullptr) modbus_mapping_free(d.map);
  d.map = nullptr;
  d.bound_port = 0;
}

std::string ModbusServer::error() const {
  std::lock_guard<std::mutex> l(impl_->err_mu);
  return impl_->err;
}

int ModbusServer::boundPort() const { return impl_->bound_port.load(); }

void ModbusServer::update(const Measurement& m) {
  if (m.axis < 0 || m.axis >= impl_->num_axes) {
    impl_->updates_ignored.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  impl_->slots[m.axis].store(m);
}

void ModbusServer::setAxisSettings(int axis, const AxisSettings& settings) {
  if (axis < 0 || axis >= impl_->num_axes) return;
  std::lock_guard<std::mutex> l(impl_->settings_mu);
  impl_->settings[axis] = settings;
}

int ModbusServer::commandFd() const { return impl_->cmd_fd; }

std::vector<ModbusCommand> ModbusServer::takeCommands() {
  Impl& d = *impl_;
  std::lock_guard<std::mutex> l(d.cmd_mu);
  std::uint64_t v;
  [[maybe_unused]] ssize_t n = ::read(d.cmd_fd, &v, sizeof v);  // reset while holding the lock
  std::vector<ModbusCommand> out(d.commands.begin(), d.commands.end());
  d.commands.clear();
  return out;
}

ModbusServerStats ModbusServer::stats() const {
  std::lock_guard<std::mutex> l(impl_->stats_mu);
  ModbusServerStats s = impl_->st;
  s.updates_ignored = impl_->updates_ignored.load(std::memory_order_relaxed);
  return s;
}

}  // namespace gonio::bus::modbus
