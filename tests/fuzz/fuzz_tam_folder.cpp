// The TAM folder reader (tam/folder.h): the input is tam.json; the folder holds the images
// of a small valid TAM (two tones, levels of 8 and 16 pixels, threshold maps), so a manifest
// can name real files, missing ones, wrong sizes, or paths out of the folder.

#include "core/diagnostics.h"
#include "io/image_io.h"
#include "tam/folder.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  using namespace inkpass;
  io::WriteOptions data;
  data.data = true;
  for (int level : {0, 1}) {
    const int size = level == 0 ? 8 : 16;
    for (const char* name : {"t0", "t1", "th"}) {
      Image image(size, size);
      Plane& p = image.add_channel("Y");
      for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) p.at(x, y) = float((x + y) % 2);
      io::write_image(
          image,
          (fuzz::scratch_folder() / (std::string(name) + "_l" + std::to_string(level) + ".png"))
              .string(),
          data);
    }
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace inkpass;
  fuzz::input_file("tam.json", data, size);
  try {
    const tam::Tam tam = tam::read_tam_folder(fuzz::scratch_folder());
    if (tam.tones() < 2 || tam.levels() < 1) __builtin_trap();
  } catch (const Failure& f) {
    (void)f.what();
  }
  return 0;
}
