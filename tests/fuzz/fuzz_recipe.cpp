// libFuzzer target: the recipe JSON parser, then what playback does with a recipe: its duration, its AUs and the
// JSON written back (which must parse again).
#include "fuzz_support.hpp"

#include "facsmap/animation/recipe.hpp"

#include <cstdlib>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    facsmap::fuzz::refusalsOnly([&] {
        const facsmap::Recipe recipe = facsmap::parseRecipe(facsmap::fuzz::text(data, size), "fuzz.json");
        (void)recipe.duration();
        (void)recipe.requiredAus();
        // A recipe that parsed is valid, so what recipeToJson writes of it must parse back.
        const std::string written = facsmap::recipeToJson(recipe);
        try {
            (void)facsmap::parseRecipe(written, "recipeToJson");
        } catch (const facsmap::Error&) {
            std::abort();
        }
    });
    return 0;
}
