#pragma once
// The TAM generator's version. It is part of tam_params_hash, so TAMs cached on disk by an
// older generator are not reused: change it whenever a change alters the generated pixels.

namespace inkpass::tam {

inline constexpr const char* kGeneratorVersion = "inkpass-tam-1";

}  // namespace inkpass::tam
