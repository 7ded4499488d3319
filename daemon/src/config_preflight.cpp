// What a start needs of the machine beyond the config's values: folders that
// exist and are writable, devices that are there. goniod checks these before
// it starts and `--check-config` checks the same, so a config that passes
// `--check-config` starts (on this machine, as this user).
#include <net/if.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>

#include "gonio/daemon/config.h"

namespace gonio::daemon {
namespace {

namespace fs = std::filesystem;

std::string quoted(const std::string& s) { return "'" + s + "'"; }

bool writableFolder(const fs::path& p) {
  std::error_code ec;
  return fs::is_directory(p, ec) && access(p.c_str(), W_OK | X_OK) == 0;
}

// A folder goniod may create: it exists and is writable, or its nearest
// existing ancestor is a writable folder.
std::string creatableFolder(const std::string& key, const std::string& dir) {
  std::error_code ec;
  const fs::path p = fs::absolute(dir, ec);
  if (fs::exists(p, ec)) {
    if (!fs::is_directory(p, ec)) return key + ": " + quoted(dir) + " is not a folder";
    if (!writableFolder(p)) return key + ": the folder " + quoted(dir) + " is not writable";
    return {};
  }
  fs::path up = p.parent_path();
  while (!up.empty() && !fs::exists(up, ec) && up != up.parent_path()) up = up.parent_path();
  if (!writableFolder(up))
    return key + ": " + quoted(dir) + " does not exist and cannot be created (" +
           quoted(up.string()) + " is not a writable folder)";
  return {};
}

// A file goniod appends to or creates: its folder exists and is writable; if
// it exists, it is writable (a FIFO or a terminal is fine).
std::string writableFile(const std::string& key, const std::string& file) {
  if (file.empty()) return key + ": is empty";
  std::error_code ec;
  const fs::path p = fs::absolute(file, ec);
  if (fs::is_directory(p, ec)) return key + ": " + quoted(file) + " is a folder, not a file";
  if (fs::exists(p, ec)) {
    if (access(p.c_str(), W_OK) != 0) return key + ": " + quoted(file) + " is not writable";
    return {};
  }
  if (!fs::is_directory(p.parent_path(), ec))
    return key + ": the folder of " + quoted(file) + " does not exist";
  if (!writableFolder(p.parent_path()))
    return key + ": the folder of " + quoted(file) + " is not writable";
  return {};
}

std::string canProblem(const CanOutputConfig& can) {
  if (!can.enabled) return {};
  if (can.transport == "log") return writableFile("outputs.can.log_path", can.log_path);
  if (can.interface.empty() || can.interface.size() >= IF_NAMESIZE)
    return "outputs.can.interface: " + quoted(can.interface) + " is not an interface name (1-" +
           std::to_string(IF_NAMESIZE - 1) + " characters)";
  if (if_nametoindex(can.interface.c_str()) == 0)
    return "outputs.can.interface: there is no network interface " + quoted(can.interface) +
           " (`ip link` lists them)";
  return {};
}

std::string modbusProblem(const ModbusOutputConfig& mb) {
  if (!mb.enabled || mb.server.transport != "rtu") return {};
  struct stat st {};
  if (stat(mb.server.rtu_device.c_str(), &st) != 0)
    return "outputs.modbus.rtu_device: there is no " + quoted(mb.server.rtu_device);
  if (!S_ISCHR(st.st_mode))
    return "outputs.modbus.rtu_device: " + quoted(mb.server.rtu_device) + " is not a serial device";
  if (access(mb.server.rtu_device.c_str(), R_OK | W_OK) != 0)
    return "outputs.modbus.rtu_device: " + quoted(mb.server.rtu_device) +
           " cannot be opened for reading and writing by this user";
  return {};
}

}  // namespace

std::vector<std::string> DaemonConfig::startProblems() const {
  std::vector<std::string> found;
  for (const std::string& p :
       {creatableFolder("state_dir", state_dir),
        session_log.empty() ? std::string() : writableFile("session_log", session_log),
        canProblem(can), modbusProblem(modbus)})
    if (!p.empty()) found.push_back(p);
  return found;
}

}  // namespace gonio::daemon
