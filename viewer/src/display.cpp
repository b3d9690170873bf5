// The X display check, in its own file because Xlib.h defines macros
// (None, Bool, Status) that clash with other headers.
#include <chrono>
#include <cstdlib>
#include <mutex>
#include <string>
#include <thread>

#include "exclone/viewer/scene.h"

#include <X11/Xlib.h>

namespace exclone::viewer {
namespace {

bool Fail(std::string* why, const std::string& message) {
  if (why) *why = message;
  return false;
}

}  // namespace

bool DisplayAvailable(std::string* why) {
  const char* display = std::getenv("DISPLAY");
  if (display == nullptr || *display == '\0') {
    return Fail(why, "no X display: $DISPLAY is not set (run under "
                     "`xvfb-run -a` on a headless machine)");
  }
  // The first successful connection is kept open for the life of the
  // process: an X server (Xvfb in particular) resets when its last client
  // disconnects, and a connection attempted during that reset (VTK's, right
  // after this check) fails and VTK aborts.
  static std::mutex mutex;
  const std::lock_guard<std::mutex> lock(mutex);
  static Display* kept = nullptr;
  static std::string kept_name;
  if (kept != nullptr && kept_name == display) return true;
  Display* connection = nullptr;
  for (int attempt = 0; attempt < 5 && connection == nullptr; ++attempt) {
    connection = XOpenDisplay(display);
    if (connection == nullptr) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }
  if (connection == nullptr) {
    return Fail(why, std::string("cannot open X display '") + display +
                         "' (run under `xvfb-run -a`)");
  }
  if (kept != nullptr) XCloseDisplay(kept);
  kept = connection;
  kept_name = display;
  return true;
}

}  // namespace exclone::viewer
