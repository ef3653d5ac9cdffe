// The compiled plants by CorePlant.kind (pusupu.simulation.core_scenario.PLANT_KINDS): one row
// per kind, its factory defined with its class (so this file parses no Pinocchio header).

#include "plant.hpp"

#include <stdexcept>
#include <string>

#include "input.hpp"

namespace pusupu {

std::unique_ptr<Plant> make_pinocchio_plant(nb::handle plant);  // pinocchio_plant.cpp
std::unique_ptr<Plant> make_minimal_plant(nb::handle plant);    // kane.cpp

namespace {

struct Kind {
  const char *name;
  std::unique_ptr<Plant> (*make)(nb::handle plant);
};
const Kind kinds[] = {{"pinocchio", make_pinocchio_plant}, {"minimal", make_minimal_plant}};

}  // namespace

std::unique_ptr<Plant> make_plant(nb::handle plant) {
  const std::string kind = scalar<std::string>(plant, "kind");
  std::string known;
  for (const Kind &k : kinds) {
    if (kind == k.name) return k.make(plant);
    known += (known.empty() ? "'" : ", '") + std::string(k.name) + "'";
  }
  throw std::invalid_argument("unknown plant kind '" + kind +
                              "': the compiled core has a plant class for " + known + " only");
}

}  // namespace pusupu
