/* SPDX-License-Identifier: Apache-2.0 */
/* Consumer of the installed pkg-config file, in C99: prints the library version and checks that the
 * library that is loaded is the one whose header it was compiled against. */
#include <glovekit/glovekit.h>

#include <stdio.h>
#include <string.h>

int main(void) {
  const char *loaded = gk_version_string();
  gk_init_options options = GK_INIT_OPTIONS_INIT;
  printf("GloveKit %s (pkg-config consumer)\n", loaded);
  if (gk_version() != GK_VERSION) {
    fprintf(stderr, "gk_version() is 0x%x, the header says 0x%x\n", (unsigned)gk_version(),
            (unsigned)GK_VERSION);
    return 1;
  }
  if (strcmp(loaded, GK_EXPECTED_VERSION_STRING) != 0) {
    fprintf(stderr, "gk_version_string() is %s, expected %s\n", loaded, GK_EXPECTED_VERSION_STRING);
    return 1;
  }
  options.log_level = GK_LOG_LEVEL_OFF;
  if (gk_init(&options) != GK_OK || gk_is_initialized() != 1 || gk_shutdown() != GK_OK) {
    fprintf(stderr, "init/shutdown failed: %s\n", gk_last_error_message());
    return 1;
  }
  return 0;
}
