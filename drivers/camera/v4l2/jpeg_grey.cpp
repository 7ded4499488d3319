#include "jpeg_grey.h"

#include <csetjmp>
#include <cstdio>

// jpeglib.h needs size_t and FILE declared first.
#include <jpeglib.h>

namespace gonio::camera {
namespace {

// libjpeg reports errors through error_exit (which must not return) and
// warnings through emit_message(-1); both are kept as the frame's refusal.
struct StrictErrors {
  jpeg_error_mgr mgr;
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX] = {0};
  int warnings = 0;
};

void onError(j_common_ptr c) {
  auto* e = reinterpret_cast<StrictErrors*>(c->err);
  c->err->format_message(c, e->message);
  std::longjmp(e->jump, 1);
}

void onMessage(j_common_ptr c, int level) {
  if (level >= 0) return;  // trace messages
  auto* e = reinterpret_cast<StrictErrors*>(c->err);
  if (e->warnings++ == 0) c->err->format_message(c, e->message);
}

// The scanlines straight into *out; false on a warning (the data is corrupt).
bool readScanlines(jpeg_decompress_struct* d, StrictErrors* e, cv::Mat* out) {
  while (d->output_scanline < d->output_height) {
    JSAMPROW row = out->ptr<unsigned char>(static_cast<int>(d->output_scanline));
    jpeg_read_scanlines(d, &row, 1);
    if (e->warnings) return false;
  }
  return true;
}

}  // namespace

bool decodeJpegGrey(const unsigned char* data, std::size_t size, int width, int height,
                    cv::Mat* out, std::string* why) {
  jpeg_decompress_struct d{};
  StrictErrors e;
  d.err = jpeg_std_error(&e.mgr);
  e.mgr.error_exit = onError;
  e.mgr.emit_message = onMessage;
  if (setjmp(e.jump)) {
    jpeg_destroy_decompress(&d);
    *why = std::string("a corrupt JPEG frame (") + e.message + ")";
    return false;
  }
  jpeg_create_decompress(&d);
  jpeg_mem_src(&d, data, static_cast<unsigned long>(size));
  jpeg_read_header(&d, TRUE);
  d.out_color_space = JCS_GRAYSCALE;  // the Y plane; no colour conversion
  jpeg_start_decompress(&d);
  bool ok = static_cast<int>(d.output_width) == width &&
            static_cast<int>(d.output_height) == height && d.output_components == 1;
  if (!ok) {
    *why = "a JPEG frame of " + std::to_string(d.output_width) + "x" +
           std::to_string(d.output_height) + ", not " + std::to_string(width) + "x" +
           std::to_string(height);
  } else {
    out->create(height, width, CV_8UC1);
    ok = readScanlines(&d, &e, out) && (jpeg_finish_decompress(&d), e.warnings == 0);
    if (!ok) *why = std::string("a corrupt JPEG frame (") + e.message + ")";
  }
  jpeg_destroy_decompress(&d);
  return ok;
}

}  // namespace gonio::camera
