// The volk loader, compiled into the engine: Debian ships volk as source only (volk.h + volk.c).
// volk.c is valid C++, so it joins the engine's C++ sources instead of needing a C target.
#include <volk.c>
