// makeDbc(): the DBC text for an encoder config, so the shipped
// config/gonio.dbc and a rig's own base id / stride / id width can never
// drift from what encode() writes (a test compares the shipped file).
#include <cstdio>
#include <sstream>
#include <string>

#include "gonio/bus/can/encoder.h"

namespace gonio::bus::can {
namespace {

struct Signal {
  const char* name;
  int start_bit;
  int bits;
  bool is_signed;
  const char* factor;
  const char* min;
  const char* max;
  const char* unit;
  const char* comment;
};

constexpr Signal kAngleSignals[] = {
    {"Angle", 0, 32, true, "0.0001", "-180", "180", "deg",
     "Rotation angle, tare and direction applied, in (-180, 180]. -2147483648 = invalid."},
    {"Ok", 32, 1, false, "1", "0", "1", "",
     "1: Angle is a valid, fresh measurement; never set together with a fault bit."},
    {"NoTarget", 33, 1, false, "1", "0", "1", "", "No target or too few corners in the frame."},
    {"Ineligible", 34, 1, false, "1", "0", "1", "",
     "View too oblique to measure (Dong 2015 sec. 5.B.1)."},
    {"CalibrationMissing", 35, 1, false, "1", "0", "1", "", "No valid axis calibration loaded."},
    {"CameraFault", 36, 1, false, "1", "0", "1", "", "Camera stopped, errored or disconnected."},
    {"Stale", 37, 1, false, "1", "0", "1", "", "No fresh measurement within the stale timeout."},
    {"Uncertain", 38, 1, false, "1", "0", "1", "",
     "Sigma, residual or ambiguity gate refused the angle."},
    {"Disabled", 39, 1, false, "1", "0", "1", "", "Measurement disabled by command."},
    {"CalibrationMismatch", 40, 1, false, "1", "0", "1", "",
     "The calibration no longer fits the images (camera moved, zoomed or rolled since "
     "calibration): raised after a configured number of consecutive frames whose residuals "
     "it cannot explain. Recalibrate the axis."},
    {"StateRefused", 41, 1, false, "1", "0", "1", "",
     "The axis's stored tare/direction/enable was refused at start-up and no earlier good copy "
     "exists: no angle until a command or a reload sets a valid one."},
    {"StatusReserved", 42, 6, false, "1", "0", "63", "", "Status bits 10..15, reserved (0)."},
    {"Counter", 48, 8, false, "1", "0", "255", "",
     "Publish counter mod 256, equal in every frame of one publish."},
    {"Points", 56, 8, false, "1", "0", "255", "", "Target corners used, saturates at 255."},
};
constexpr Signal kRateSignals[] = {
    {"Rate", 0, 24, true, "0.001", "-8388.607", "8388.607", "deg/s",
     "Filtered angular rate, saturates at +-8388.607. -8388608 = invalid: the angle is not Ok "
     "or the rate is not known yet (at start, after a reload or a jump, until the rate filter "
     "has converged)."},
    {"Sigma", 24, 16, false, "0.0001", "0", "6.5535", "deg",
     "1-sigma of Angle. 65535 = 6.5535 deg or more, or unknown."},
    {"Latency", 40, 16, false, "0.01", "0", "655.35", "ms",
     "Frame capture to result ready, saturates at 655.35."},
    {"Counter", 56, 8, false, "1", "0", "255", "", "Same as Counter of the ANGLE frame."},
};
constexpr Signal kRateSigmaSignals[] = {
    {"RateSigma", 0, 16, false, "0.001", "0", "65.535", "deg/s",
     "1-sigma of Rate (the rate filter's covariance, checked against the true rate in "
     "bench/README.md). 65535 = 65.535 deg/s or more, or unknown (whenever Rate is Invalid)."},
    {"Reserved", 16, 40, false, "1", "0", "1099511627775", "", "Reserved (0)."},
    {"Counter", 56, 8, false, "1", "0", "255", "", "Same as Counter of the ANGLE frame."},
};
constexpr Signal kTimeSignals[] = {
    {"CaptureTime", 0, 56, false, "1", "0", "72057594037927935", "us",
     "Frame capture time, microseconds since the Unix epoch (CLOCK_REALTIME). 0 = unknown."},
    {"Counter", 56, 8, false, "1", "0", "255", "", "Same as Counter of the ANGLE frame."},
};
constexpr Signal kCommandSignals[] = {
    {"Code", 0, 8, false, "1", "1", "4", "", "1 tare, 2 clear tare, 3 enable, 4 disable."},
    {"CodeCheck", 8, 8, false, "1", "0", "255", "",
     "Bitwise NOT of Code; frames with a wrong check are ignored."},
    {"RefAngle", 16, 32, true, "0.0001", "-180", "180", "deg",
     "Tare only: the angle the current position shall read (0 if DLC is 2). Bytes 6..7 must be 0."},
};

std::string hex(std::uint32_t v, int digits = 0) {
  char b[16];
  std::snprintf(b, sizeof b, "%0*X", digits, v);
  return b;
}

template <std::size_t N>
void message(std::ostringstream& bo, std::ostringstream& cm, std::uint32_t dbc_id,
             const std::string& name, const char* sender, const char* receiver, const char* comment,
             const Signal (&signals)[N]) {
  bo << "BO_ " << dbc_id << " " << name << ": 8 " << sender << "\n";
  for (const Signal& s : signals) {
    bo << " SG_ " << s.name << " : " << s.start_bit << "|" << s.bits << "@1"
       << (s.is_signed ? "-" : "+") << " (" << s.factor << ",0) [" << s.min << "|" << s.max
       << "] \"" << s.unit << "\" " << receiver << "\n";
  }
  bo << "\n";
  cm << "CM_ BO_ " << dbc_id << " \"" << comment << "\";\n";
  for (const Signal& s : signals)
    cm << "CM_ SG_ " << dbc_id << " " << s.name << " \"" << s.comment << "\";\n";
}

}  // namespace

std::string makeDbc(const CanEncoderConfig& config) {
  const CanEncoder enc(config);
  // DBC marks a 29-bit id by setting bit 31 of the message id.
  auto dbcId = [&](int axis, std::uint32_t offset) {
    return enc.frameId(axis, offset) | (config.extended_ids ? 0x80000000u : 0u);
  };
  std::ostringstream bo, cm, ba, val;
  for (int a = 0; a < config.axis_count; ++a) {
    const std::string p = "GONIO_A" + std::to_string(a) + "_";
    const std::string axis = "axis " + std::to_string(a);
    message(bo, cm, dbcId(a, kAngleOffset), p + "ANGLE", "GONIO", "BENCH",
            ("Angle and status of " + axis + ", sent on every publish.").c_str(), kAngleSignals);
    val << "VAL_ " << dbcId(a, kAngleOffset) << " Angle -2147483648 \"Invalid\" ;\n";
    if (config.send_rate_frame) {
      message(bo, cm, dbcId(a, kRateOffset), p + "RATE", "GONIO", "BENCH",
              ("Rate, sigma and latency of " + axis + ", sent with each ANGLE frame.").c_str(),
              kRateSignals);
      val << "VAL_ " << dbcId(a, kRateOffset) << " Rate -8388608 \"Invalid\" ;\n";
    }
    if (config.send_time_frame) {
      message(bo, cm, dbcId(a, kTimeOffset), p + "TIME", "GONIO", "BENCH",
              ("Capture time of " + axis + ", sent with each ANGLE frame.").c_str(), kTimeSignals);
    }
    if (config.send_rate_frame) {
      message(bo, cm, dbcId(a, kRateSigmaOffset), p + "RATESIGMA", "GONIO", "BENCH",
              ("Uncertainty of the rate of " + axis + ", sent with each RATE frame.").c_str(),
              kRateSigmaSignals);
      val << "VAL_ " << dbcId(a, kRateSigmaOffset) << " RateSigma 65535 \"Unknown\" ;\n";
    }
    if (config.commands_enabled) {
      message(bo, cm, dbcId(a, kCommandOffset), p + "CMD", "BENCH", "GONIO",
              ("Command to " + axis + " (DLC 2 or 8), e.g. tare: cansend can0 " +
               hex(enc.frameId(a, kCommandOffset), config.extended_ids ? 8 : 3) + "#01FE.")
                  .c_str(),
              kCommandSignals);
      val << "VAL_ " << dbcId(a, kCommandOffset)
          << " Code 1 \"Tare\" 2 \"ClearTare\" 3 \"Enable\" 4 \"Disable\" ;\n";
    }
    if (config.publish_period_ms > 0) {
      for (std::uint32_t off : {kAngleOffset, kRateOffset, kTimeOffset, kRateSigmaOffset}) {
        if (((off == kRateOffset || off == kRateSigmaOffset) && !config.send_rate_frame) ||
            (off == kTimeOffset && !config.send_time_frame))
          continue;
        ba << "BA_ \"GenMsgCycleTime\" BO_ " << dbcId(a, off) << " " << config.publish_period_ms
           << ";\n";
      }
    }
  }
  std::ostringstream out;
  out << "VERSION \"\"\n\n\nNS_ :\n\tCM_\n\tBA_DEF_\n\tBA_\n\tVAL_\n\tBA_DEF_DEF_\n\nBS_:\n\n"
      << "BU_: GONIO BENCH\n\n\n"
      << bo.str()
      << "CM_ \"gonio vision goniometer. Generated by gonio::bus::can::makeDbc (base id 0x"
      << hex(config.base_id) << ", axis stride 0x" << hex(config.axis_stride)
      << (config.extended_ids ? ", 29-bit ids" : ", 11-bit ids")
      << "). Little-endian signals; ids per axis a: base + a * stride + offset (ANGLE 0, RATE 1, "
         "TIME 2, RATESIGMA 3, CMD 8).\";\n"
      << cm.str();
  if (config.publish_period_ms > 0) {
    out << "BA_DEF_ BO_ \"GenMsgCycleTime\" INT 0 65535;\nBA_DEF_DEF_ \"GenMsgCycleTime\" 0;\n"
        << ba.str();
  }
  out << val.str();
  return out.str();
}

}  // namespace gonio::bus::can
