// libFuzzer target, end to end: the bytes go to a scene file and through what `caustica check`
// does with one (load, validate, pack for the GPU, frame parameters). See properties.hpp.
//
// Every packed value must also be finite in float (the validated model keeps its numbers within
// single precision); CAUSTICA_FUZZ_STRICT_FLOAT=0 leaves that property out.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <unistd.h>

#define CAUSTICA_PROPERTIES_PACK 1
#include "properties.hpp"

namespace {

const std::string& scenePath() {
    static const std::string path = [] {
        const char* dir = std::getenv("TMPDIR");
        return std::string(dir && *dir ? dir : "/tmp") + "/caustica-fuzz-check-" + std::to_string(::getpid()) + ".scene";
    }();
    return path;
}

bool strictFloat() {
    static const bool strict = [] {
        const char* v = std::getenv("CAUSTICA_FUZZ_STRICT_FLOAT");
        return !(v && *v == '0');
    }();
    return strict;
}

struct RemoveAtExit {
    ~RemoveAtExit() { std::remove(scenePath().c_str()); }
} removeAtExit;

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string& path = scenePath();
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) {
        std::perror(path.c_str());
        std::abort();
    }
    if (size > 0 && std::fwrite(data, 1, size, f) != size) std::abort();
    std::fclose(f);
    std::string_view text(reinterpret_cast<const char*>(data), size);
    std::string failure = caustica::fuzz::checkFile(path, text, strictFloat());
    if (!failure.empty()) {
        std::fprintf(stderr, "fuzz_check: property violated: %s\n", failure.c_str());
        __builtin_trap();
    }
    return 0;
}
