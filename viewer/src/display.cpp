// The X display check, in its own file because Xlib.h defines macros
// (None, Bool, Status) that clash with other headers.
#include <cstdlib>
#include <string>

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
  Display* connection = XOpenDisplay(display);
  if (connection == nullptr) {
    return Fail(why, std::string("cannot open X display '") + display +
                         "' (run under `xvfb-run -a`)");
  }
  XCloseDisplay(connection);
  return true;
}

}  // namespace exclone::viewer
