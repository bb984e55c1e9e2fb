// SPDX-License-Identifier: Apache-2.0
// Build rules of the GloveKit runtime module: Live Link source over libglovekit's C API.
//
// Where libglovekit comes from, first match wins:
//   1. Source/ThirdParty/GloveKit/ inside this plugin, as the CMake target gk_unreal_stage lays
//      it out (bindings/unreal/README in the repository):
//        include/glovekit/glovekit.h, include/glovekit/firmware.h
//        lib/Linux/x86_64-unknown-linux-gnu/libglovekit.so and libglovekit.so.0
//        lib/Win64/glovekit.lib (import library), bin/Win64/glovekit.dll
//   2. the environment variable GLOVEKIT_SDK_DIR: an installed GloveKit prefix (include/ and
//      lib/ or lib/x86_64-linux-gnu/ on Linux; include/, lib/glovekit.lib and bin/glovekit.dll
//      on Windows).
// The shared library is a runtime dependency: it is copied next to the module's binary and
// staged with a packaged game.
using System;
using System.Collections.Generic;
using System.IO;
using UnrealBuildTool;

public class GloveKit : ModuleRules
{
	public GloveKit(ReadOnlyTargetRules Target) : base(Target)
	{
		PCHUsage = PCHUsageMode.UseExplicitOrSharedPCHs;
		CppStandard = CppStandardVersion.Cpp17;

		PublicDependencyModuleNames.AddRange(new string[] { "Core", "CoreUObject", "Engine", "LiveLinkInterface" });
		PrivateDependencyModuleNames.AddRange(new string[] { "Projects" });

		string Sdk = FindSdk();
		PublicIncludePaths.Add(Path.Combine(Sdk, "include"));

		if (Target.Platform == UnrealTargetPlatform.Linux)
		{
			string LibDir = FirstDirectoryWith(Sdk, "libglovekit.so.0", new string[] {
				Path.Combine("lib", "Linux", "x86_64-unknown-linux-gnu"),
				Path.Combine("lib", "x86_64-linux-gnu"),
				"lib" });
			PublicAdditionalLibraries.Add(Path.Combine(LibDir, "libglovekit.so"));
			// The SONAME the module's binary asks for; staged next to it.
			RuntimeDependencies.Add("$(BinaryOutputDir)/libglovekit.so.0", Path.Combine(LibDir, "libglovekit.so.0"));
			PublicDefinitions.Add("GLOVEKIT_LIBRARY_NAME=\"libglovekit.so.0\"");
		}
		else if (Target.Platform == UnrealTargetPlatform.Win64)
		{
			string LibDir = FirstDirectoryWith(Sdk, "glovekit.lib", new string[] { Path.Combine("lib", "Win64"), "lib" });
			string BinDir = FirstDirectoryWith(Sdk, "glovekit.dll", new string[] { Path.Combine("bin", "Win64"), "bin" });
			PublicAdditionalLibraries.Add(Path.Combine(LibDir, "glovekit.lib"));
			// Delay-loaded: the module loads it from the plugin's binaries folder at startup.
			PublicDelayLoadDLLs.Add("glovekit.dll");
			RuntimeDependencies.Add("$(BinaryOutputDir)/glovekit.dll", Path.Combine(BinDir, "glovekit.dll"));
			PublicDefinitions.Add("GLOVEKIT_LIBRARY_NAME=\"glovekit.dll\"");
		}
		else
		{
			throw new BuildException("GloveKit: libglovekit is built for Linux and Win64 only, not for " + Target.Platform);
		}
	}

	private string FindSdk()
	{
		string ThirdParty = Path.GetFullPath(Path.Combine(ModuleDirectory, "..", "ThirdParty", "GloveKit"));
		string FromEnvironment = Environment.GetEnvironmentVariable("GLOVEKIT_SDK_DIR");
		List<string> Tried = new List<string>();
		foreach (string Candidate in new string[] { ThirdParty, FromEnvironment })
		{
			if (string.IsNullOrEmpty(Candidate))
			{
				continue;
			}
			Tried.Add(Candidate);
			if (File.Exists(Path.Combine(Candidate, "include", "glovekit", "glovekit.h")))
			{
				return Candidate;
			}
		}
		throw new BuildException("GloveKit: include/glovekit/glovekit.h not found in " + string.Join(" or ", Tried) +
			": stage the SDK into Source/ThirdParty/GloveKit (cmake --build <build> --target gk_unreal_stage) or set GLOVEKIT_SDK_DIR to an installed GloveKit");
	}

	private static string FirstDirectoryWith(string Sdk, string FileName, string[] RelativeDirs)
	{
		foreach (string Relative in RelativeDirs)
		{
			string Dir = Path.Combine(Sdk, Relative);
			if (File.Exists(Path.Combine(Dir, FileName)))
			{
				return Dir;
			}
		}
		throw new BuildException("GloveKit: " + FileName + " not found under " + Sdk + " in " + string.Join(", ", RelativeDirs));
	}
}
