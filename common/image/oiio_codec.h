// The C interface between pw::image (image.cpp) and its OpenImageIO module (oiio_codec.cpp,
// loaded with dlopen). Errors: non-zero return and a message in `err`.
#pragma once

#include <cstddef>

extern "C" {

struct PwOiioPixels {
  int width, height, channels;
  void* data;  // width * height * channels values (uint8 or float), rows top-down; pw_oiio_free
};

// Writes `data` (uint8, or float when is_float) to `path` in the format that the extension of
// `format_path` names.
typedef int (*PwOiioWriteFn)(const char* format_path, const char* path, int width, int height,
                             int channels, int is_float, const void* data, char* err,
                             size_t err_len);
// Reads every channel of the first subimage as uint8 (or float when as_float).
typedef int (*PwOiioReadFn)(const char* path, int as_float, PwOiioPixels* out, char* err,
                            size_t err_len);
typedef void (*PwOiioFreeFn)(void* data);

int pw_oiio_write(const char* format_path, const char* path, int width, int height, int channels,
                  int is_float, const void* data, char* err, size_t err_len);
int pw_oiio_read(const char* path, int as_float, PwOiioPixels* out, char* err, size_t err_len);
void pw_oiio_free(void* data);
}
