// A main() for the fuzz targets without libFuzzer (g++ builds, ctest): runs every file of the given
// corpus directories (or files) through LLVMFuzzerTestOneInput, then a fixed number of seeded random
// mutations of them (bit flips, byte changes, inserted and deleted runs, splices of two inputs,
// truncations). Deterministic in --seed; a crash or abort fails the run and leaves its input in
// ./fuzz-crash-input.
//   fuzz_<target> [--mutations=N] [--seed=S] [--max-len=B] <corpus dir or file>...
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace {

using Input = std::vector<std::uint8_t>;

Input read_input(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return Input(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// The input being run: a crash (abort, segfault) writes it to ./fuzz-crash-input before dying.
const Input* current = nullptr;

extern "C" void save_current_and_die(int sig) {
  if (current != nullptr) {
    const int fd = ::open("fuzz-crash-input", O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      (void)!::write(fd, current->data(), current->size());
      ::close(fd);
    }
  }
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

void run(const Input& in) {
  current = &in;
  LLVMFuzzerTestOneInput(in.empty() ? nullptr : in.data(), in.size());
  current = nullptr;
}

Input mutate(const std::vector<Input>& corpus, std::mt19937_64& rng, std::size_t max_len) {
  Input m = corpus[rng() % corpus.size()];
  const int edits = 1 + static_cast<int>(rng() % 8);
  static const std::uint8_t interesting[] = {0,   1,   0x7f, 0x80, 0xff, '"', '{', '}', '[',  ']',
                                             ',', ':', '-',  'e',  '9',  '0', '.', 'n', '\\', '\n'};
  for (int e = 0; e < edits; ++e) {
    const std::size_t pos = m.empty() ? 0 : rng() % m.size();
    switch (rng() % 7) {
      case 0:
        if (!m.empty()) m[pos] = static_cast<std::uint8_t>(m[pos] ^ (1u << (rng() % 8)));
        break;
      case 1:
        if (!m.empty()) m[pos] = interesting[rng() % sizeof interesting];
        break;
      case 2: {  // insert a short run
        const std::size_t n = 1 + rng() % 8;
        for (std::size_t i = 0; i < n; ++i)
          m.insert(m.begin() + static_cast<std::ptrdiff_t>(pos), interesting[rng() % sizeof interesting]);
        break;
      }
      case 3: {  // delete a run
        if (m.empty()) break;
        const std::size_t n = std::min<std::size_t>(1 + rng() % 16, m.size() - pos);
        m.erase(m.begin() + static_cast<std::ptrdiff_t>(pos),
                m.begin() + static_cast<std::ptrdiff_t>(pos + n));
        break;
      }
      case 4: {  // splice: a run of another input over this one
        const Input& other = corpus[rng() % corpus.size()];
        if (other.empty()) break;
        const std::size_t from = rng() % other.size();
        const std::size_t n = std::min<std::size_t>(1 + rng() % 64, other.size() - from);
        m.insert(m.begin() + static_cast<std::ptrdiff_t>(pos),
                 other.begin() + static_cast<std::ptrdiff_t>(from),
                 other.begin() + static_cast<std::ptrdiff_t>(from + n));
        break;
      }
      case 5:  // truncate
        m.resize(pos);
        break;
      default: {  // a digit run: numbers that overflow, or lose precision
        const std::size_t n = 1 + rng() % 24;
        for (std::size_t i = 0; i < n; ++i)
          m.insert(m.begin() + static_cast<std::ptrdiff_t>(pos), static_cast<std::uint8_t>('0' + rng() % 10));
        break;
      }
    }
  }
  if (m.size() > max_len) m.resize(max_len);
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  long mutations = 1000;
  std::uint64_t seed = 1;
  std::size_t max_len = 1 << 20;
  std::vector<Input> corpus;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.rfind("--mutations=", 0) == 0) {
      mutations = std::strtol(a.c_str() + 12, nullptr, 10);
    } else if (a.rfind("--seed=", 0) == 0) {
      seed = std::strtoull(a.c_str() + 7, nullptr, 10);
    } else if (a.rfind("--max-len=", 0) == 0) {
      max_len = std::strtoull(a.c_str() + 10, nullptr, 10);
    } else if (std::filesystem::is_directory(a)) {
      std::vector<std::filesystem::path> files;
      for (const auto& f : std::filesystem::directory_iterator(a))
        if (f.is_regular_file()) files.push_back(f.path());
      std::sort(files.begin(), files.end());  // deterministic order
      for (const auto& f : files) corpus.push_back(read_input(f));
    } else {
      corpus.push_back(read_input(a));
    }
  }
  if (const char* env = std::getenv("RACETICK_FUZZ_MUTATIONS")) mutations = std::strtol(env, nullptr, 10);
  for (const int sig : {SIGABRT, SIGSEGV, SIGBUS, SIGFPE, SIGILL}) std::signal(sig, save_current_and_die);
  if (corpus.empty()) corpus.emplace_back();
  for (const Input& in : corpus) run(in);
  run(Input{});
  std::mt19937_64 rng(seed);
  for (long i = 0; i < mutations; ++i) run(mutate(corpus, rng, max_len));
  std::printf("%zu corpus inputs and %ld mutations ran clean\n", corpus.size(), mutations);
  return 0;
}
