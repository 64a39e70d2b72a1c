# wingbeat_ns: the bundled incompressible Navier-Stokes solver (MAC grid, PETSc KSP, IB).
find_package(PkgConfig REQUIRED)
pkg_check_modules(PETSC REQUIRED IMPORTED_TARGET PETSc)
find_package(MPI REQUIRED COMPONENTS CXX)
file(GLOB WINGBEAT_NS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(wingbeat_ns ${WINGBEAT_NS_SOURCES})
target_link_libraries(wingbeat_ns PUBLIC wingbeat_core PkgConfig::PETSC MPI::MPI_CXX
                      PRIVATE wingbeat_warnings)
