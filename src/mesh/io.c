/* Mesh file formats, chosen by extension. */
#include <ermorph/private/meshimpl.h>

typedef enum { ERM_FORMAT_UNKNOWN, ERM_FORMAT_FE, ERM_FORMAT_OFF, ERM_FORMAT_VTU, ERM_FORMAT_HDF5 } ErmFileFormat;

static ErmFileFormat ErmFileFormatFromName(const char name[])
{
  const char *dot = strrchr(name, '.');

  if (!dot) return ERM_FORMAT_UNKNOWN;
  if (!strcmp(dot, ".fe")) return ERM_FORMAT_FE;
  if (!strcmp(dot, ".off")) return ERM_FORMAT_OFF;
  if (!strcmp(dot, ".vtu")) return ERM_FORMAT_VTU;
  if (!strcmp(dot, ".h5")) return ERM_FORMAT_HDF5;
  return ERM_FORMAT_UNKNOWN;
}

PetscErrorCode ErmMeshLoad(MPI_Comm comm, const char name[], ErmMesh *mesh)
{
  PetscFunctionBeginUser;
  switch (ErmFileFormatFromName(name)) {
  case ERM_FORMAT_FE:
    PetscCall(ErmMeshLoadFE(comm, name, mesh));
    break;
  case ERM_FORMAT_OFF:
    PetscCall(ErmMeshLoadOFF(comm, name, mesh));
    break;
  case ERM_FORMAT_HDF5:
    PetscCall(ErmMeshLoadHDF5(comm, name, mesh, NULL));
    break;
  default:
    SETERRQ(comm, PETSC_ERR_ARG_WRONG, "Cannot read mesh file %s: the extension must be .fe, .off or .h5", name);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshSave(ErmMesh mesh, const char name[])
{
  PetscFunctionBeginUser;
  switch (ErmFileFormatFromName(name)) {
  case ERM_FORMAT_FE:
    PetscCall(ErmMeshSaveFE(mesh, name));
    break;
  case ERM_FORMAT_OFF:
    PetscCall(ErmMeshSaveOFF(mesh, name));
    break;
  case ERM_FORMAT_VTU:
    PetscCall(ErmMeshSaveVTU(mesh, name, 0, NULL));
    break;
  case ERM_FORMAT_HDF5:
    PetscCall(ErmMeshSaveHDF5(mesh, name, NULL));
    break;
  default:
    SETERRQ(mesh->comm, PETSC_ERR_ARG_WRONG, "Cannot write mesh file %s: the extension must be .fe, .off, .vtu or .h5", name);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}
