// goniod's configuration (config/goniod.yaml documents every key). Each
// section is a struct with defaults and a validate() whose message names the
// key as goniod.yaml spells it and the bad value (AxisConfig's keys relative
// to its entry in `axes`); loadConfig() maps the keys, reports
// DaemonConfig::problems() (the first, and how many more) and names the file. Relative paths:
// inputs (calibration, scene, image folders, state_dir) are relative to the config file's folder;
// outputs (logs) to the working directory.
#pragma once

#include <string>
#include <vector>

#include "gonio/bus/can/candump_log.h"
#include "gonio/bus/can/encoder.h"
#include "gonio/bus/modbus/modbus_server.h"
#include "gonio/camera/camera_config.h"
#include "gonio/io/result.h"
#include "gonio/vision/frame_measurer.h"
#include "gonio/vision/rate_filter.h"

namespace gonio::daemon {

struct AxisConfig {
  std::string name;              // [a-z0-9_-]+, unique; names the state file
  std::string calibration_path;  // axis calibration (cv::FileStorage YAML)
  camera::CameraConfig camera;
  std::string scene_path;  // synthetic camera: the calibration file it renders (truth)
  vision::AngleEstimatorOptions estimator;
  vision::TrackerOptions tracker;
  vision::RateFilterOptions rate;
  vision::FrameMeasurerOptions measurerOptions() const { return {estimator, tracker, tracking}; }
  bool tracking = true;  // false: full detection on every frame
  // This many consecutive frames that the calibration no longer fits
  // (calibration_mismatch or residual) raise the CalibrationMismatch alarm;
  // as many consecutive ok frames, or a calibration reload, clear it.
  int mismatch_alarm_frames = 5;
  int direction = 1;  // default sign (the state file's tare/direction win)

  // The first problem, e.g. "direction: must be 1 or -1, not 2".
  io::Status validate() const;
};

struct CanOutputConfig {
  bool enabled = true;
  std::string transport = "log";  // "log" (candump file) or "socketcan"
  std::string log_path = "goniod-can.log";
  std::string interface = "can0";
  bus::can::CanEncoderConfig encoder;

  // Keys under outputs.can; the encoder's ids are checked only when enabled.
  io::Status validate() const;
};

struct ModbusOutputConfig {
  bool enabled = true;
  bus::modbus::ModbusServerConfig server;

  // Keys under outputs.modbus, checked only when enabled.
  io::Status validate() const;
};

struct DaemonConfig {
  std::string path;  // the file read (absolute)
  std::string state_dir = "/var/lib/goniod";
  int stale_timeout_ms = 150;  // no fresh measurement for this long: stale
  std::string session_log;     // CSV of every measurement ("" = none)
  std::vector<AxisConfig> axes;
  CanOutputConfig can;
  ModbusOutputConfig modbus;

  // Everything, the sections' validate() included, and the names unique.
  io::Status validate() const;
  // The first problem of every section (each axis, outputs.can, ...) in the
  // order of the file: validate() gives the first of them.
  std::vector<std::string> problems() const;
  // What a start needs of this machine (config_preflight.cpp): state_dir a
  // writable folder or creatable, the session log and the CAN log writable,
  // the CAN interface and the Modbus serial device present. Checked by
  // `--check-config` and before a start, so a config that passes starts.
  std::vector<std::string> startProblems() const;
};

io::Result<DaemonConfig> loadConfig(const std::string& path);

}  // namespace gonio::daemon
